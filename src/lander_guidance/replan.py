"""Re-planning in flight: the landing SOCP solved again from the current state.

Two entry points on a :class:`Replanner`, which keeps the release problem (vehicle, target,
constraints, propellant reserve) and the built SOCPs:

* :meth:`Replanner.resolve`: the fixed-time re-solve, one SOCP from ``state`` with ``t_go_s``
  to go (new Parameter values, nothing rebuilt);
* :meth:`Replanner.replan`: from a state ``t_now_s`` into a previous path, a short search over
  the time to go around what that path has left, then the best landing found.

Both return a :class:`~lander_guidance.search.GuidanceResult` and never raise: bad input gives
INVALID_REQUEST naming the field, no landing INFEASIBLE, a solver failure ERROR. The new path's
``t_s[0] = 0`` is the instant of ``state``.

What a re-plan needs that the release plan does not
    * The initial mass is the current mass, and the propellant bound is what is left of the
      release plan's allowance: the final mass stays above the release problem's reserve
      m_reserve = m_dry + (1 - lambda) m_prop,0 (eq. 19). The re-plan problem is the release
      problem with ``wet_mass_kg`` = the current mass and the propellant fraction
      lambda' = (m - m_reserve) / (m - m_dry), which gives the same reserve. No allowance
      left (m <= m_reserve) is INFEASIBLE.
    * The remaining time may be short: the node count never drops below
      ``ReplanOptions.min_nodes``, so a short re-plan has a higher node rate.
    * The state may break a path constraint slightly. The altitude floor (eq. 20) is enforced at
      every node, the first included, so a start 1 cm below the target altitude would make
      every plan infeasible. A start at most ``floor_tolerance_m`` below the floor is lifted
      onto it (the reason says by how much; the controller tracks the path from the true state
      and absorbs the offset like any tracking error); further below is INFEASIBLE naming
      ``state.pos_world_m``. Speed limits broken by the state are INFEASIBLE with the limit
      named (:func:`~lander_guidance.search.boundary_conflict`).

Node rate (fewer nodes towards the end)
    A re-plan is solved at ``nodes_per_second`` (5 by default, a third of the release plan's 15)
    and the node count is rounded up to ``node_count_step`` (8): one build then serves every
    time to go of a band, so the node count steps down as the remaining time shrinks and a
    flight touches a handful of builds, all made by :meth:`Replanner.prepare` before the first
    re-plan. Against 15 nodes/s (``bench/bench_guidance.py``, section rate) 5 nodes/s costs at
    most 0.06 kg of propellant (0.016 %) and moves the path by at most 0.22 m; at 4 nodes/s
    three of 54 states on the release plan no longer land in the time left (the plan rides the
    upper thrust bound, and the coarser grid moves the shortest landing time past it).
    The node count is also capped (``max_nodes``, 25): with more than 4.8 s to go the grid is
    coarser (1.7 nodes/s at 14 s), which the next re-plan, half a second later, refines. The
    solver's time grows with the node count, and at 25 nodes a fixed-time re-solve takes
    about 15 QOCO iterations of 0.14 ms; in the offline flights of the six input sets the cap
    changed the propellant by -2.1 to +1.6 kg and the touchdowns not at all (README, "Fast
    re-solve"). A state that lands in the time left at 5 nodes/s may then need one or two
    extension steps more.
    ``lander_guidance.sampling`` gives a path at any node rate, exactly for the planned thrust.

Search (``SearchRule.EDGE``, the default)
    The improved GNC's vehicle hovers at about its initial weight, so its propellant grows with
    the time of flight at about the hover burn (27 kg/s): the least propellant is the shortest
    time that lands, and the plan rides the upper thrust bound. A re-plan from a state near the
    path in force therefore first tries the time left on it and keeps it when it lands (one
    solve). When it does not (the state needs a little more braking than the bound allows in
    the time left), longer times are tried, ``search_extend_step_s`` (0.02 s) longer first, the
    step growing threefold, and the edge is bisected to ``t_f_tolerance_s``. In the offline
    flights of the six input sets the time left landed in about half the re-plans and 0.02 s
    more in nearly all the others (the controller flies a little behind its plan), 1.5 solves
    a re-plan on average (``bench/bench_guidance.py``, section replan, and README). Shorter
    times are tried only where slack was measured to come from (``ShorterTimes.WHERE_SLACK``):
    at the first re-plan of a flight (the release plan was made at 15 nodes/s; the re-plan's
    grid lands about 0.06 s sooner) and after a search that lengthened the time by more than
    one step, by what it added (an extension needed for one state's error is mostly not needed
    half a second later). ``Replanner.last_shift_s`` keeps what the last search moved;
    :meth:`Replanner.prepare` starts a flight. ``SearchRule.GOLDEN`` keeps the search before:
    a golden section over a window around the time left (about five solves a re-plan).

Solver
    The probes of the search go to QOCO alone (``PROBE_SOLVER``, setup kept, at most 25
    iterations): QOCO has no infeasibility certificate, so a probe for which it finds no
    feasible point (``qoco_direct.NO_FEASIBLE_POINT``) counts as not landing and the search
    moves on, instead of ECOS spending 7-12 iterations to certify it; any other QOCO failure
    goes to ``CERTIFY_SOLVER`` (ECOS, then Clarabel). The probes that place the edge or take
    slack back, where QOCO converges slowly, and the fixed-time re-solve go to
    ``REPLAN_SOLVER`` (QOCO, then ECOS, then Clarabel). The re-plan's QOCO runs with a static
    regularisation of 1e-9 (``qoco_direct.STATIC_REG_P``). All solve the same cvxpy problems as
    the reference path (the planner's default order, ECOS first); tests compare them.
"""

from __future__ import annotations

import enum
import math
import time
from dataclasses import dataclass, field, replace
from typing import Protocol

import numpy as np

from lander_core.problem import ProblemError
from lander_core.types import GuidancePath, GuidanceStatus
from lander_guidance import flyable
from lander_guidance.problem import Discretisation, GuidanceProblem
from lander_guidance.qoco_direct import NO_FEASIBLE_POINT, STATIC_REG_P
from lander_guidance.search import (
    GuidanceOptions,
    GuidancePlanner,
    GuidanceResult,
    Probe,
    boundary_conflict,
    result_of,
    with_descent,
)
from lander_guidance.socp import (
    Objective,
    SocpSolution,
    SolverSettings,
    SolveStatus,
    optional_constraints,
)

#: QOCO first (setup reused), ECOS to certify what QOCO cannot, Clarabel last: for a solve
#: expected to land (the release planner's fast order).
FAST_SOLVER = SolverSettings(solvers=("QOCO", "ECOS", "CLARABEL"))
#: the same order for a re-plan, QOCO with the static regularisation that keeps it within 27
#: iterations on the improved GNC's re-plans (``qoco_direct.STATIC_REG_P``)
REPLAN_SOLVER = replace(FAST_SOLVER, qoco_static_reg=STATIC_REG_P)
#: ECOS first: for a solve that may not land. ECOS certifies infeasibility in 7-9 iterations;
#: QOCO has no certificate and runs to its iteration limit first.
CERTIFY_SOLVER = SolverSettings(solvers=("ECOS", "CLARABEL"))
#: QOCO alone, for a probe of the search: one for which it finds no feasible point (at the
#: iteration limit or stopped far from feasible, ``qoco_direct.NO_FEASIBLE_POINT``) counts as
#: not landing, instead of ECOS spending 7-12 iterations to certify it. With QOCO's static
#: regularisation (``qoco_direct``) the landing probes of the improved GNC's offline flights
#: converged in 10-23 iterations (279 measured; the bench's fixed-time re-solves took up to 26);
#: infeasible ones run to the limit or stop far from feasible. A landing missed at the limit
#: costs only the time the search then moves by.
PROBE_SOLVER = SolverSettings(solvers=("QOCO",), qoco_max_iters=25, qoco_static_reg=STATIC_REG_P)

_GOLDEN = (3.0 - math.sqrt(5.0)) / 2.0


class StateLike(Protocol):
    """What a re-plan reads of a state (``lander_core.types.VehicleState`` has it)."""

    pos_world_m: np.ndarray
    vel_world_m_s: np.ndarray
    mass_kg: float


@dataclass(frozen=True)
class FlightState:
    """A centre-of-mass state to re-plan from (world frame, Z up, SI units)."""

    pos_world_m: np.ndarray
    vel_world_m_s: np.ndarray
    mass_kg: float


class SearchRule(enum.Enum):
    """How a re-plan searches its time to go around the time left on the path in force."""

    #: the shortest time that lands near the time left: shorter times while they land, longer
    #: ones when the time left does not. It is the least propellant when the propellant grows
    #: with the time of flight, as for the improved GNC's vehicle (at about the hover burn,
    #: 27 kg/s: its plan rides the upper thrust bound)
    EDGE = "edge"
    #: the least propellant over a window around the time left (golden section), longer times
    #: when the time left does not land
    GOLDEN = "golden"


class ShorterTimes(enum.Enum):
    """When a search by SearchRule.EDGE whose time left landed tries shorter times."""

    NEVER = "never"
    #: the first search of a flight (the release plan was made on another grid) and a search
    #: after one that lengthened the time by more than one step (what it added may have been
    #: needed for that state only): the two measured sources of slack; otherwise the time left
    #: is kept (one solve)
    WHERE_SLACK = "where_slack"
    ALWAYS = "always"


@dataclass(frozen=True)
class ReplanOptions:
    """How a re-plan discretises, searches and solves."""

    nodes_per_second: float = 5.0
    node_count_step: int = 8  # node counts are 1 + a multiple of this
    min_nodes: int = 9
    #: the node count never exceeds this (None: no cap): a time to go longer than
    #: ``(max_nodes - 1) / nodes_per_second`` (4.8 s) is solved at the lower node rate
    #: ``(max_nodes - 1) / t_go``
    max_nodes: int | None = 25
    search_rule: SearchRule = SearchRule.EDGE
    shorter_times: ShorterTimes = ShorterTimes.WHERE_SLACK
    #: EDGE: the first shorter time is this much shorter (after a search that lengthened the
    #: time by more than ``search_extend_step_s``: by what it added), the step growing by
    #: ``search_extend_growth`` while they land; GOLDEN: the window's half width
    search_half_width_s: float = 0.05
    #: when the time left does not land: longer times, up to this much longer, in steps that
    #: start at ``search_extend_step_s`` and grow by ``search_extend_growth``
    search_extend_s: float = 2.0
    search_extend_step_s: float = 0.02
    search_extend_growth: float = 3.0
    search_probes: int = 7  # solves of the short search, at most
    t_f_tolerance_s: float = 0.05  # the search stops when its bracket is this narrow
    min_time_of_flight_s: float = 0.2  # no probe is shorter than this
    floor_tolerance_m: float = 0.05  # a start this far below the altitude floor is lifted
    allow_min_landing_error: bool = True
    #: wall-clock limit; the best landing found so far is kept (None: none, the search ends at
    #: its probe count only: a run that must repeat exactly, as the offline runner's, cannot
    #: depend on how loaded the machine is)
    time_budget_s: float | None = 0.2
    solver: SolverSettings = field(default_factory=lambda: REPLAN_SOLVER)  # expected to land
    certify_solver: SolverSettings = field(default_factory=lambda: CERTIFY_SOLVER)  # may not
    #: EDGE: every probe of the search; one for which QOCO finds no feasible point counts as
    #: not landing (no certificate asked for), one that fails otherwise goes to
    #: ``certify_solver``
    probe_solver: SolverSettings = field(default_factory=lambda: PROBE_SOLVER)
    #: GOLDEN: whether the first probe (the time left) counts as expected to land; later
    #: probes do when a shorter time of the same search landed
    first_probe_expected: bool = False

    def validate(self) -> list[str]:
        errors = []
        positive = ("nodes_per_second", "search_half_width_s", "search_extend_s",
                    "search_extend_step_s", "t_f_tolerance_s", "min_time_of_flight_s",
                    "time_budget_s")  # fmt: skip
        for key in positive:
            value = getattr(self, key)
            if key == "time_budget_s" and value is None:
                continue
            if not (_is_number(value) and math.isfinite(value) and value > 0.0):
                errors.append(f"replan_options.{key}: must be > 0, got {value!r}")
        value = self.floor_tolerance_m
        if not (_is_number(value) and math.isfinite(value) and value >= 0.0):
            errors.append(f"replan_options.floor_tolerance_m: must be >= 0, got {value!r}")
        for key, low in (("node_count_step", 1), ("min_nodes", 3), ("search_probes", 1)):
            value = getattr(self, key)
            if not isinstance(value, int) or isinstance(value, bool) or value < low:
                errors.append(f"replan_options.{key}: must be an integer >= {low}, got {value!r}")
        cap = self.max_nodes
        low = self.min_nodes if isinstance(self.min_nodes, int) else 3  # (a bad one: named above)
        if cap is not None and (
            not isinstance(cap, int) or isinstance(cap, bool) or cap < max(low, 3)
        ):
            errors.append(
                f"replan_options.max_nodes: must be None or an integer >= min_nodes "
                f"({self.min_nodes}), got {cap!r}"
            )
        for key, kind in (("search_rule", SearchRule), ("shorter_times", ShorterTimes)):
            if not isinstance(getattr(self, key), kind):
                errors.append(
                    f"replan_options.{key}: must be one of {[r.value for r in kind]}, got "
                    f"{getattr(self, key)!r}"
                )
        growth = self.search_extend_growth
        if not (_is_number(growth) and math.isfinite(growth) and growth >= 1.0):
            errors.append(f"replan_options.search_extend_growth: must be >= 1, got {growth!r}")
        for key in ("solver", "certify_solver", "probe_solver"):
            if not getattr(self, key).solvers:
                errors.append(f"replan_options.{key}.solvers: must name at least one solver")
        return errors

    def node_count(self, t_go_s: float) -> int:
        """Node count of a re-plan over ``t_go_s``: at least ``nodes_per_second``, rounded up,
        at least ``min_nodes`` and at most ``max_nodes``."""
        needed = max(int(math.ceil(self.nodes_per_second * t_go_s - 1e-9)), 1)
        step = self.node_count_step
        count = max(self.min_nodes, int(math.ceil(needed / step)) * step + 1)
        return count if self.max_nodes is None else min(count, self.max_nodes)


def repeatable(options: ReplanOptions | None = None) -> ReplanOptions:
    """``options`` (default: the defaults) without the wall-clock budget, for runs that must
    give the same flight on any machine under any load."""
    return replace(options or ReplanOptions(), time_budget_s=None)


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)


class _Deadline(Exception):
    pass


class Replanner:
    """Re-plans one landing (the release problem) from states met in flight.

    Keeps a :class:`GuidancePlanner` for its built SOCPs (``planner`` may be shared with the
    service that made the release plan).
    """

    def __init__(
        self,
        problem: GuidanceProblem,
        options: ReplanOptions | None = None,
        planner: GuidancePlanner | None = None,
    ) -> None:
        """Raises ValueError naming the field when ``problem`` or ``options`` is bad (a
        re-plan itself never raises)."""
        self.problem = problem
        self.options = options or ReplanOptions()
        errors = list(problem.validate()) + self.options.validate()
        if errors:
            raise ValueError("; ".join(errors))
        self.planner = planner or GuidancePlanner(GuidanceOptions(solver=self.options.solver))
        self.reserve_mass_kg = problem.reserve_mass_kg
        self.optional = optional_constraints(problem)
        #: how far the last search moved the time to go (the time chosen minus the time left);
        #: None before the first search of a flight (:meth:`prepare` starts one) and after one
        #: that found no pinpoint landing. SearchRule.EDGE looks for shorter times from it.
        self.last_shift_s: float | None = None

    # -- warm-up --------------------------------------------------------------------------
    def new_flight(self) -> None:
        """Forget the last search and the solvers' workspaces: the next re-plan is the first of
        a flight, and the flight does not depend on the flights before it (:meth:`prepare`
        calls this)."""
        self.last_shift_s = None
        self.planner.forget_solver_state()

    def prepare(self, t_go_max_s: float) -> float:
        """Build and set up, before flight, the SOCP of every node count a re-plan over at most
        ``t_go_max_s`` uses (its search included, and the minimum-landing-error pair when that
        fallback is on), so that no re-plan pays for a build. Returns the wall time spent."""
        wall0 = time.perf_counter()
        self.new_flight()
        opt = self.options
        t_max = t_go_max_s + max(opt.search_extend_s, opt.search_half_width_s)
        times = np.linspace(0.0, t_max, int(math.ceil(t_max * opt.nodes_per_second)) * 4 + 2)
        counts = sorted({opt.node_count(t) for t in times[1:]})
        release = replace(self.problem, time_of_flight_s=None)
        # (objective, the solver orders it is solved with, the miss bound it needs)
        uses = [(Objective.MIN_FUEL, (opt.solver, opt.certify_solver), None)]
        if opt.allow_min_landing_error:
            uses.append((Objective.MIN_MISS, (opt.certify_solver,), None))
            uses.append((Objective.MIN_FUEL_WITHIN_MISS, (opt.solver,), 1.0))
        for n in counts:
            t_f = max((n - 1) / opt.nodes_per_second, opt.min_time_of_flight_s)
            for objective, orders, miss_max_m in uses:
                socp = self.planner.socp(n, objective, self.optional)
                # built before or not, each flight sets its solvers up on its own release
                for settings in orders:
                    # compiles the problem once and sets up each solver path on it
                    first = replace(settings, solvers=settings.solvers[:1])
                    socp.solve(release, t_f, first, miss_max_m)
        return time.perf_counter() - wall0

    # -- the two entry points -------------------------------------------------------------
    def resolve(
        self, state: StateLike, t_go_s: float, thrust_accel_m_s2: np.ndarray | None = None
    ) -> GuidanceResult:
        """The fixed-time re-solve: one SOCP from ``state`` with ``t_go_s`` to go
        (``thrust_accel_m_s2`` as for :meth:`search`)."""
        return self._guarded(state, t_go_s, search=False, thrust_accel_m_s2=thrust_accel_m_s2)

    def replan(
        self, state: StateLike, t_now_s: float, previous: GuidanceResult | GuidancePath
    ) -> GuidanceResult:
        """From ``state`` at ``t_now_s`` on the clock of ``previous`` (its path's t_s), search
        the time to go around what ``previous`` has left and return the best landing."""
        wall0 = time.perf_counter()
        try:
            path = previous.path if isinstance(previous, GuidanceResult) else previous
            if path is None:
                return _invalid("previous: holds no path to re-plan from", wall0)
            if not _is_number(t_now_s) or not math.isfinite(t_now_s):
                return _invalid(f"t_now_s: must be a finite number, got {t_now_s!r}", wall0)
            t_go = float(path.t_f_s) - float(t_now_s)
        except Exception as exc:  # noqa: BLE001 - a re-plan reports, never raises
            return _invalid(f"previous: malformed ({type(exc).__name__}: {exc})", wall0)
        if t_go <= 0.0:
            return _invalid(
                f"t_now_s: {t_now_s:g} s is not before the end of the previous path "
                f"(t_f = {path.t_f_s:g} s)",
                wall0,
            )
        return self._guarded(state, t_go, search=True)

    def search(
        self, state: StateLike, t_go_s: float, thrust_accel_m_s2: np.ndarray | None = None
    ) -> GuidanceResult:
        """The short search around ``t_go_s`` to go from ``state``; ``thrust_accel_m_s2``: the
        thrust acceleration flown now, whose horizontal part the plan starts from when the
        problem bounds the lateral jerk (None: zero)."""
        return self._guarded(state, t_go_s, search=True, thrust_accel_m_s2=thrust_accel_m_s2)

    # -- internals ------------------------------------------------------------------------
    def _guarded(
        self, state: StateLike, t_go_s: float, search: bool, thrust_accel_m_s2=None
    ) -> GuidanceResult:
        wall0 = time.perf_counter()
        run = None
        try:
            problem, note = self._problem_at(state, t_go_s, thrust_accel_m_s2)
            if isinstance(problem, GuidanceResult):
                result = problem
            else:
                run = _ReplanRun(self, problem, wall0)
                result = run.search(t_go_s) if search else run.fixed(t_go_s)
                if search:
                    landed = result.status is GuidanceStatus.OPTIMAL
                    self.last_shift_s = float(result.t_f_s) - t_go_s if landed else None
                if note:
                    result.reason = f"{result.reason} ({note})"
                    if result.path is not None:
                        result.path = replace(result.path, message=result.reason)
        except Exception as exc:  # noqa: BLE001 - a re-plan reports, never raises
            result = GuidanceResult(
                GuidanceStatus.ERROR, f"internal error: {type(exc).__name__}: {exc}"
            )
        if run is not None:
            result.probes = run.probes
            result.solver_time_s = run.solver_time_s
            result.n_builds = run.n_builds()
            result.t_f_bracket_s = run.bracket
        result.solve_time_s = time.perf_counter() - wall0
        return result

    def _problem_at(
        self, state: StateLike, t_go_s: float, thrust_accel_m_s2=None
    ) -> tuple[GuidanceProblem | GuidanceResult, str]:
        """The re-plan problem from ``state`` with the thrust flown now (``None``: the release
        problem's), or a result saying why there is none; and a note of any adjustment made to
        the state."""
        wall0 = time.perf_counter()
        if not _is_number(t_go_s) or not math.isfinite(t_go_s) or t_go_s <= 0.0:
            return _invalid(f"t_go_s: must be a finite number > 0, got {t_go_s!r}", wall0), ""
        try:
            pos = np.array(state.pos_world_m, dtype=float).reshape(-1)
            vel = np.array(state.vel_world_m_s, dtype=float).reshape(-1)
            mass = state.mass_kg
        except (AttributeError, TypeError, ValueError) as exc:
            return _invalid(f"state: malformed ({type(exc).__name__}: {exc})", wall0), ""
        errors = []
        for label, arr in (("state.pos_world_m", pos), ("state.vel_world_m_s", vel)):
            if arr.shape != (3,):
                errors.append(f"{label}: expected 3 numbers, got {arr.size}")
            elif not np.all(np.isfinite(arr)):
                errors.append(f"{label}: all values must be finite, got {arr.tolist()}")
        veh = self.problem.vehicle
        if not _is_number(mass) or not math.isfinite(mass):
            errors.append(f"state.mass_kg: must be a finite number, got {mass!r}")
        elif not veh.dry_mass_kg < mass <= veh.wet_mass_kg * (1.0 + 1e-9):
            errors.append(
                f"state.mass_kg: must be in ({veh.dry_mass_kg:g}, {veh.wet_mass_kg:g}] kg "
                f"(dry, wet), got {mass:g}"
            )
        if errors:
            return _invalid("; ".join(errors), wall0), ""
        mass = min(float(mass), veh.wet_mass_kg)
        m_res = self.reserve_mass_kg
        if mass <= m_res * (1.0 + 1e-12):
            return _infeasible(
                f"state.mass_kg: the propellant allowance is spent ({mass:.3f} kg left, "
                f"reserve {m_res:.3f} kg)",
                wall0,
            ), ""
        note = ""
        floor_z = float(self.problem.target_pos_m[2])
        below = floor_z - pos[2]
        if below > 0.0:
            tol = self.options.floor_tolerance_m
            if below > tol:
                return _infeasible(
                    f"state.pos_world_m: z = {pos[2]:g} m lies {below:.3g} m below the altitude "
                    f"floor {floor_z:g} m (tolerance {tol:g} m)",
                    wall0,
                ), ""
            pos[2] = floor_z
            note = f"start lifted {below:.3g} m onto the altitude floor"
        lam = (mass - m_res) / (mass - veh.dry_mass_kg)
        problem = replace(
            self.problem,
            vehicle=replace(veh, wet_mass_kg=mass),
            initial_pos_m=pos,
            initial_vel_m_s=vel,
            constraints=replace(self.problem.constraints, max_propellant_fraction=lam),
            discretisation=Discretisation(nodes_per_second=self.options.nodes_per_second),
            time_of_flight_s=None,
        )
        if thrust_accel_m_s2 is not None:
            problem = replace(problem, initial_thrust_accel_m_s2=thrust_accel_m_s2)
        errors = problem.validate()
        if errors:
            return _invalid("; ".join(errors), wall0), ""
        conflict = boundary_conflict(problem)
        if conflict:
            return _infeasible(conflict, wall0), ""
        return problem, note


class _ReplanRun:
    """State of one re-plan or re-solve."""

    def __init__(self, owner: Replanner, problem: GuidanceProblem, wall0: float) -> None:
        self.owner = owner
        self.problem = problem
        self.options = owner.options
        self.wall0 = wall0
        self.probes: list[Probe] = []
        self.solver_time_s = 0.0
        self.cache_size0 = len(owner.planner.cached_keys)
        self.bracket = (math.nan, math.nan)

    def n_builds(self) -> int:
        return len(self.owner.planner.cached_keys) - self.cache_size0

    def solve(
        self, t_f_s: float, n: int, objective: Objective, miss_max_m: float | None = None,
        expected: bool = True, settings: SolverSettings | None = None,
    ) -> SocpSolution:  # fmt: skip
        """One probe; ``expected``: expected to land (the fast solver order), else the order
        that certifies infeasibility quickly; ``settings``, when given, instead of both."""
        budget = self.options.time_budget_s
        if self.probes and budget is not None and time.perf_counter() - self.wall0 > budget:
            raise _Deadline
        socp = self.owner.planner.socp(n, objective, self.owner.optional)
        if settings is None:
            settings = self.options.solver if expected else self.options.certify_solver
        sol = socp.solve(self.problem, t_f_s, settings, miss_max_m)
        self.solver_time_s += sol.solver_time_s
        self.probes.append(_probe(sol, objective))
        return sol

    # -- fixed time -----------------------------------------------------------------------
    def fixed(self, t_go: float) -> GuidanceResult:
        self.bracket = (t_go, t_go)
        n = self.options.node_count(t_go)
        sol = self.solve(t_go, n, Objective.MIN_FUEL)
        if sol.ok:
            return self._result(sol, GuidanceStatus.OPTIMAL, "re-plan: pinpoint landing, "
                                "minimum propellant")  # fmt: skip
        if sol.status is SolveStatus.ERROR:
            return _failure(sol)
        reason = f"no pinpoint landing at t_go = {t_go:.3f} s"
        try:
            return self._no_pinpoint(t_go, n, reason)
        except _Deadline:
            return GuidanceResult(
                GuidanceStatus.INFEASIBLE,
                f"{reason}; time budget of {self.options.time_budget_s:g} s spent before a "
                "minimum-landing-error re-plan",
            )

    # -- short search ---------------------------------------------------------------------
    def search(self, t_go: float) -> GuidanceResult:
        """A landing near ``t_go`` to go, the least propellant the search finds.

        EDGE (the default): ``t_go`` lands, and is kept; by ``shorter_times``, shorter times
        are tried first where slack may be (the first search of a flight: ``search_half_width_s``
        shorter; after one that lengthened the time by more than a step: by what it added), the
        step growing by ``search_extend_growth`` while they land, the shortest that landed
        kept. It does not (the state is a little off a path that rides the upper thrust bound,
        so a landing needs more time): longer times, the step starting at
        ``search_extend_step_s`` and growing likewise, up to ``search_extend_s``, then the edge
        between the last time that does not land and the first that does is bisected to
        ``t_f_tolerance_s``. The time left and the longer steps go to ``probe_solver`` (QOCO
        alone); the bisection and the shorter times, where QOCO converges slowly, to ``solver``
        (QOCO, then ECOS). When no probe landed, the longest time tried is solved again by
        ``certify_solver``, which certifies what QOCO cannot.

        GOLDEN: ``t_go`` lands, and a golden section over t_go - w, t_go, t_go + w (w =
        ``search_half_width_s``) looks for less propellant; it does not, and the extension
        above runs, its probes sent to ``solver`` or ``certify_solver`` by whether they are
        expected to land.

        Either way, with no landing found, t_go - w once; at most ``search_probes`` solves (a
        certifying solve aside); with no pinpoint landing, the minimum-landing-error pair at the
        longest time tried.
        """
        opt = self.options
        edge = opt.search_rule is SearchRule.EDGE
        w = opt.search_half_width_s
        floor_t = max(opt.min_time_of_flight_s, 0.5 * t_go)
        lo = max(t_go - w, floor_t)
        hi = t_go + max(opt.search_extend_s, w)
        # one build for the whole search around t_go ...
        n_core = opt.node_count(t_go + (opt.search_extend_step_s if edge else w))
        self.bracket = (lo, hi)
        best: SocpSolution | None = None
        last_error: SocpSolution | None = None
        n_errors = 0  # probes that failed for a solver error (not for not landing)
        tried: list[float] = []
        landed: list[float] = []

        def f(t: float, settings: SolverSettings | None = None) -> float:
            nonlocal best, last_error, n_errors
            # ... and times beyond it at the re-plan's node rate
            n = max(n_core, opt.node_count(t))
            if settings is None and edge:
                settings = opt.probe_solver
            if tried:
                expected = bool(landed) and t >= min(landed)
            else:
                expected = opt.first_probe_expected
            tried.append(t)
            sol = self.solve(t, n, Objective.MIN_FUEL, expected=expected, settings=settings)
            no_point = sol.status is SolveStatus.ERROR and NO_FEASIBLE_POINT in sol.note
            if settings is opt.probe_solver and sol.status is SolveStatus.ERROR and not no_point:
                # a feasible point it could not finish (or a numerical error): that says nothing
                # about landing, so the certifying order answers
                sol = self.solve(t, n, Objective.MIN_FUEL, settings=opt.certify_solver)
                no_point = False
            if not sol.ok:
                if sol.status is SolveStatus.ERROR and not (no_point and edge):
                    last_error, n_errors = sol, n_errors + 1
                return math.inf
            landed.append(t)
            if best is None or sol.fuel_kg < best.fuel_kg:
                best = sol
            return sol.fuel_kg

        def left() -> bool:
            return len(self.probes) < opt.search_probes

        def refine(t: float) -> float:
            # a probe that places the edge or takes slack back: QOCO, then ECOS to certify what
            # QOCO did not solve (near the edge QOCO converges slowly and may miss a landing)
            return f(t, opt.solver if edge else None)

        certified = ""
        try:
            f_go = f(t_go)
            if math.isfinite(f_go):
                if edge:
                    # shorter times where there may be slack: the first search of a flight
                    # (the release plan had another grid), or after a search that lengthened
                    # the time by more than a step (what it added may have been needed for
                    # that state only)
                    shift = self.owner.last_shift_s
                    if opt.shorter_times is ShorterTimes.ALWAYS or (
                        opt.shorter_times is ShorterTimes.WHERE_SLACK and shift is None
                    ):
                        self._shorten(refine, left, t_go, floor_t, w)
                    elif opt.shorter_times is ShorterTimes.WHERE_SLACK and (
                        shift > opt.search_extend_step_s * (1.0 + 1e-9)
                    ):
                        self._shorten(refine, left, t_go, floor_t, shift)
                else:
                    self._golden(f, left, lo, (t_go, f_go), min(t_go + w, hi))
            else:
                self._extend(f, refine, left, t_go, hi)
                if best is None and edge:
                    # QOCO has no certificate: what it did not solve, the certifying order does
                    f(max(tried), opt.certify_solver)
                    certified = f" (solved by {best.solver})" if best is not None else ""
                if best is None and left() and lo < t_go:
                    f(lo, opt.certify_solver if edge else None)
        except _Deadline:
            pass
        if edge:
            self.bracket = (min(tried), max(tried))
        window = f"t_go in [{self.bracket[0]:.3f}, {self.bracket[1]:.3f}] s"
        if best is not None:
            how = "the shortest landing time" if edge else "minimum propellant"
            return self._result(
                best, GuidanceStatus.OPTIMAL,
                f"re-plan: pinpoint landing, {how} over {window} (t_go {best.t_f_s:.3f} s, "
                f"{t_go:.3f} s left on the previous path){certified}",
            )  # fmt: skip
        if last_error is not None and n_errors == len(tried):
            return _failure(last_error)  # every probe a solver error: no answer, not "no landing"
        try:
            t_last = max(tried)
            n = max(n_core, opt.node_count(t_last))
            return self._no_pinpoint(t_last, n, f"no pinpoint landing for {window}")
        except _Deadline:
            return GuidanceResult(
                GuidanceStatus.INFEASIBLE,
                f"no pinpoint landing for {window}; time budget of {opt.time_budget_s:g} s "
                "spent before a minimum-landing-error re-plan",
            )

    def _shorten(self, f, left, t_go: float, floor_t: float, step: float) -> None:
        """t_go lands: shorter times while they land, from ``step`` shorter, the step growing."""
        opt = self.options
        good = t_go
        while left() and good - step >= floor_t:
            t = good - step
            if not math.isfinite(f(t)):
                return
            good, step = t, opt.search_extend_growth * step

    def _golden(self, f, left, lo: float, mid_value: tuple[float, float], hi: float) -> None:
        """Golden-section on (lo, mid, hi), given (mid, f(mid)) with mid landing."""
        mid, fb = mid_value
        fa = f(lo) if left() and lo < mid else math.inf
        fc = f(hi) if left() and hi > mid else math.inf
        a, b, c = lo, mid, hi
        if fa < fb:  # the minimum is at or below lo: the short search stops there
            a, b, c, fb = lo, lo, mid, fa
        elif fc < fb:
            a, b, c, fb = mid, hi, hi, fc
        while c - a > self.options.t_f_tolerance_s and left():
            if c - b >= b - a:
                x = b + _GOLDEN * (c - b)
                fx = f(x)
                if fx < fb:
                    a, b, fb = b, x, fx
                else:
                    c = x
            else:
                x = b - _GOLDEN * (b - a)
                fx = f(x)
                if fx < fb:
                    c, b, fb = b, x, fx
                else:
                    a = x

    def _extend(self, f, refine, left, t_go: float, hi: float) -> None:
        """t_go does not land: longer times (``f``), the step growing, then bisect the edge
        (``refine``)."""
        opt = self.options
        bad, good, step = t_go, None, opt.search_extend_step_s
        while left() and bad < hi:
            t = min(bad + step, hi)
            if math.isfinite(f(t)):
                good = t
                break
            bad, step = t, opt.search_extend_growth * step
        if good is None:
            return
        while left() and good - bad > opt.t_f_tolerance_s * (1.0 + 1e-9):
            t = 0.5 * (bad + good)
            if math.isfinite(refine(t)):
                good = t
            else:
                bad = t

    # -- no pinpoint landing: land as close as the propellant allows ----------------------
    def _no_pinpoint(self, t_go: float, n: int, reason: str) -> GuidanceResult:
        if not self.options.allow_min_landing_error:
            return GuidanceResult(GuidanceStatus.INFEASIBLE, reason)
        sol = self.solve(t_go, n, Objective.MIN_MISS, expected=False)
        if sol.ok or sol.status is SolveStatus.NOT_TIGHT:
            miss = _miss_of(sol)
            fuel_sol = self.solve(
                t_go, n, Objective.MIN_FUEL_WITHIN_MISS, miss_max_m=miss * (1 + 1e-6) + 1e-6
            )
            final = fuel_sol if fuel_sol.ok else sol
            if final.ok:
                return self._result(
                    final, GuidanceStatus.MIN_LANDING_ERROR,
                    f"{reason}; re-plan: closest landing {final.miss_distance_m:.3f} m from "
                    "the target, then minimum propellant within that distance",
                )  # fmt: skip
        if sol.status is SolveStatus.ERROR:
            return _failure(sol)
        return GuidanceResult(
            GuidanceStatus.INFEASIBLE,
            f"{reason}; no soft landing at the target altitude either (not enough thrust or "
            "propellant to stop)",
        )

    def _result(self, sol: SocpSolution, status: GuidanceStatus, reason: str) -> GuidanceResult:
        return result_of(sol, status, reason, self.problem.gravity_m_s2)


def _probe(sol: SocpSolution, objective: Objective) -> Probe:
    """A probe of the re-plan, recorded like the planner's: the solver's status and objective
    as their enums."""
    return Probe(
        t_f_s=float(sol.t_f_s), status=sol.status, fuel_kg=sol.fuel_kg,
        objective=objective, n_nodes=sol.n_nodes, miss_distance_m=sol.miss_distance_m,
        wall_time_s=sol.wall_time_s, solver_time_s=sol.solver_time_s, solver=sol.solver,
    )  # fmt: skip


def _miss_of(sol: SocpSolution) -> float:
    if sol.pos_world_m is None or sol._target_xy is None:
        return math.inf
    return float(np.linalg.norm(sol.pos_world_m[-1, :2] - sol._target_xy))


def _invalid(reason: str, wall0: float) -> GuidanceResult:
    return GuidanceResult(
        GuidanceStatus.INVALID_REQUEST, reason, solve_time_s=time.perf_counter() - wall0
    )


def _infeasible(reason: str, wall0: float) -> GuidanceResult:
    return GuidanceResult(
        GuidanceStatus.INFEASIBLE, reason, solve_time_s=time.perf_counter() - wall0
    )


def _failure(sol: SocpSolution) -> GuidanceResult:
    return GuidanceResult(
        GuidanceStatus.ERROR, f"solver failure at t_go = {sol.t_f_s:.3f} s: {sol.note}",
        solver=sol.solver, solver_note=sol.note,
    )  # fmt: skip


# -- serving release plans and re-plans ------------------------------------------------------

#: Re-planners kept between requests, one per release problem (the least recently used goes).
MAX_REPLANNERS = 4
#: A re-plan needs at least this much time before the gate of the terminal descent (or the
#: landing, without one), s: closer than that the last path and the descent fly the rest.
MIN_TIME_TO_GATE_S = 0.5


@dataclass
class Served:
    """One answer of a :class:`PathService`: the result, and the CPU it took."""

    result: GuidanceResult
    cpu_time_s: float  # process CPU time of the request (time.process_time)
    replan: bool


def release_key(problem: GuidanceProblem) -> str:
    """What identifies the landing a problem belongs to, whatever state it starts from: the
    vehicle, target, constraints, descent, discretisation and gravity (the initial state and
    the time of flight left out)."""
    parts = (
        problem.vehicle, problem.target_pos_m.tolist(), problem.target_vel_m_s.tolist(),
        problem.constraints, problem.discretisation, problem.gravity_m_s2.tolist(),
        problem.terminal_descent,
        None if problem.target_accel_m_s2 is None else problem.target_accel_m_s2.tolist(),
    )  # fmt: skip
    return repr(parts)


class PathService:
    """The guidance's answers: release plans by the reference planner (:class:`GuidancePlanner`,
    time-of-flight search) and re-plans by a :class:`Replanner` of the same landing (warm, short
    search over the time to go), each with its process CPU time. Pure: the guidance node and the
    offline runner both serve through it, so the two re-plan alike.

    A re-plan of a problem with a terminal descent re-plans to the gate (the SOCP part, with the
    plan's thrust bounds) and appends the same descent; no re-plan is served with less than
    :data:`MIN_TIME_TO_GATE_S` left before the gate.
    """

    def __init__(
        self, planner: GuidancePlanner | None = None, options: ReplanOptions | None = None
    ) -> None:
        self.planner = planner or GuidancePlanner()
        self.options = options or ReplanOptions()
        self._replanners: dict[str, Replanner] = {}

    def plan(self, problem: GuidanceProblem, *, prepare_replan: bool = False) -> Served:
        """The release plan; with ``prepare_replan`` also set up the re-planner of its landing
        (SOCP builds and solver setups, counted in this request's CPU) so no re-plan pays for
        them."""
        cpu0 = time.process_time()
        if prepare_replan:  # a flight starts: its re-plans do not depend on earlier flights'
            self.planner.forget_solver_state()
        result = self.planner.plan(problem)
        if prepare_replan and result.ok:
            try:
                self._replanner(problem).prepare(float(result.t_f_s))
            except Exception:  # noqa: BLE001 - a failed warm-up leaves re-plans to build late
                pass
        return Served(result, time.process_time() - cpu0, replan=False)

    def replan(
        self,
        problem: GuidanceProblem,
        state: StateLike,
        time_to_go_s: float,
        thrust_accel_m_s2: np.ndarray | None = None,
    ) -> Served:
        """A re-plan of ``problem``'s landing from ``state`` (``problem``'s initial state is not
        used), searching around ``time_to_go_s``, the time left on the path in force (its
        terminal descent included), starting from the thrust acceleration ``thrust_accel_m_s2``
        flown now where the lateral jerk is bounded. Never raises."""
        cpu0 = time.process_time()
        wall0 = time.perf_counter()
        try:
            result = self._replan(problem, state, time_to_go_s, thrust_accel_m_s2, wall0)
        except Exception as exc:  # noqa: BLE001 - a re-plan reports, never raises
            result = GuidanceResult(
                GuidanceStatus.ERROR, f"internal error: {type(exc).__name__}: {exc}"
            )
        result.solve_time_s = time.perf_counter() - wall0
        return Served(result, time.process_time() - cpu0, replan=True)

    def _replan(
        self, problem, state: StateLike, time_to_go_s: float, thrust_accel_m_s2, wall0: float
    ) -> GuidanceResult:
        if not _is_number(time_to_go_s) or not math.isfinite(time_to_go_s):
            return _invalid(f"time_to_go_s: must be a finite number, got {time_to_go_s!r}", wall0)
        descent = problem.terminal_descent
        t_gate = float(time_to_go_s) - (descent.duration_s if descent is not None else 0.0)
        if t_gate < MIN_TIME_TO_GATE_S:
            return _invalid(
                f"time_to_go_s: {time_to_go_s:g} s leaves {t_gate:.3f} s before the "
                f"{'gate of the terminal descent' if descent is not None else 'landing'}; a "
                f"re-plan needs at least {MIN_TIME_TO_GATE_S:g} s",
                wall0,
            )
        try:
            replanner = self._replanner(problem)
        except (ValueError, ProblemError) as exc:
            return _invalid(f"problem: {exc}", wall0)
        result = replanner.search(state, t_gate, thrust_accel_m_s2)
        return with_descent(result, problem)

    def _replanner(self, problem: GuidanceProblem) -> Replanner:
        """The re-planner of ``problem``'s landing (made once; raises ValueError or
        ProblemError naming the field for a problem that cannot be re-planned)."""
        key = release_key(problem)
        replanner = self._replanners.pop(key, None)
        if replanner is None:
            errors = problem.validate()
            if errors:
                raise ValueError("; ".join(errors))
            replanner = Replanner(
                flyable.socp_problem(replace(problem, time_of_flight_s=None)), self.options
            )
        self._replanners[key] = replanner  # most recently used last
        while len(self._replanners) > MAX_REPLANNERS:
            self._replanners.pop(next(iter(self._replanners)))
        return replanner
