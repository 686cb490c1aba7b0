"""Time-of-flight search, minimum-landing-error fallback and the planner entry point.

Its options and results (:class:`GuidanceOptions`, :class:`GuidanceResult`, :class:`Probe`) are
plain data in :mod:`lander_guidance.result`; they are importable from here too.

Bracket (why not the paper's)
    The paper searches t_f in [m_b |v_0| / rho_2, m_prop,0 / rho_1], which is not a time (kg/N).
    This module uses two necessary conditions that every feasible t_f satisfies:

    * lower bound: the thrust acceleration never exceeds a_max = rho_2 / m_reserve, so the
      displacement obeys ``|r_t - r_0| <= |v_0| t + (|g| + a_max) t^2 / 2``; t_lo is the positive
      root of that quadratic.
    * upper bound: the rocket equation gives ``integral ||u|| dt = ln(m_0 / m_f) / alpha``, and
      ``integral ||u|| dt >= |v_t - v_0 - g t_f| >= |g| t_f - |v_t - v_0|``, so
      ``t_f <= (ln(m_wet / m_reserve) / alpha + |v_t - v_0|) / |g|``; and the minimum thrust
      burns at least ``alpha rho_1 t_f``, so ``t_f <= (m_wet - m_reserve) / (alpha rho_1)``.
      t_hi is the smaller of the two (and of ``GuidanceOptions.max_time_of_flight_s``).

Search
    1. Coarse scan: ``scan_points`` values of t_f spread evenly over [t_lo, t_hi], solved at a
       fixed ``search_nodes`` (one cvxpy build serves the whole search).
    2. Golden-section on a bracketing triplet (a, b, c) with fuel(b) <= fuel(a), fuel(c), an
       infeasible probe counting as +inf. The middle point is always feasible, so every
       decision compares a new probe with a feasible one: two infeasible probes never decide a
       direction, and a minimum on the edge of the feasible window (the paper's vehicle, whose
       thrust-to-weight starts near 1, burns more the longer it flies) is approached from the
       feasible side.
    3. Final solve on the requested grid (``Discretisation.nodes_for``: nodes per second or a
       fixed count). If the finer grid moves the feasibility edge past the coarse optimum, t_f
       is stepped up by the search tolerance, doubling, until the fine problem is feasible.

    A probe whose relaxation is not tight (||u|| < sigma somewhere: only a thrust below rho_1
    would land, which happens below the shortest flyable t_f) counts as infeasible.

    Builds. The nodes per second make the final node count depend on t_f, so the search does not
    run on the final grid: every probe uses one fixed ``search_nodes`` build (40 by default), and
    only the final solve uses ``ceil(nodes_per_second * t_f) + 1`` nodes. An input set therefore
    costs two builds (one only when a planner already holds the coarse one), and a long-lived
    planner reuses both for any later request whose t_f gives the same final node count. Measured on
    the Table 2 inputs: a search at 20 to 60 nodes lands within 0.03 kg of the same optimum;
    40 nodes balances probe cost against a reliable feasibility edge.

Minimum landing error (Blackmore, Açıkmeşe and Scharf 2010)
    When no pinpoint-feasible t_f is found, the same scan is run on the minimum-landing-error
    problem (land at the target altitude and velocity, as close to the target as the propellant
    allows; its feasible window contains the pinpoint one). While no probe of that problem is
    feasible either, the scan spacing is halved (up to ``scan_refinements`` times), so a window
    narrower than the first spacing is still found. The best probe is refined by the same
    golden-section search on the miss distance. If the best miss
    is (numerically) zero the window was only narrower than the scan spacing: the pinpoint search
    restarts from that t_f. Otherwise, at the best t_f, the minimum-propellant problem within
    that miss distance is solved on the final grid and reported as MIN_LANDING_ERROR. If even the
    relaxed problem is infeasible everywhere the status is INFEASIBLE.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from lander_core.types import GuidancePath, GuidanceStatus
from lander_guidance import flyable
from lander_guidance.problem import GuidanceProblem, ProblemError
from lander_guidance.result import GuidanceOptions, GuidanceResult, Probe
from lander_guidance.socp import (
    LandingSocp,
    Objective,
    SocpSolution,
    SolveStatus,
    optional_constraints,
)

_GOLDEN = (3.0 - math.sqrt(5.0)) / 2.0  # 0.381966...


#: Optional path limits of :class:`PathConstraints`, named in the reason of a failed landing.
_OPTIONAL_LIMITS = (
    "glide_slope_deg", "max_speed_m_s", "max_descent_speed_m_s", "max_vertical_accel_m_s2",
    "max_thrust_tilt_deg", "max_lateral_jerk_m_s3", "thrust_margin",
)  # fmt: skip


def _active_limits(problem: GuidanceProblem) -> str:
    """The optional path limits a problem switches on, as ``constraints.KEY = VALUE, ...``, and
    its terminal descent."""
    c = problem.constraints
    limits = [
        f"constraints.{key} = {getattr(c, key):g}"
        for key in _OPTIONAL_LIMITS
        if getattr(c, key) is not None
    ]
    descent = problem.terminal_descent
    if descent is not None:
        limits.append(
            f"terminal_descent = {descent.gate_height_m:g} m at {descent.speed_m_s:g} m/s, "
            "hovering at the gate"
        )
    return ", ".join(limits)


def _miss_with_slack(miss_m: float) -> float:
    """A miss bound with a little slack, so round-off does not make the next solve infeasible."""
    return miss_m * (1.0 + 1e-6) + 1e-6


def time_of_flight_bracket(
    problem: GuidanceProblem, options: GuidanceOptions | None = None
) -> tuple[float, float]:
    """The physical bracket [t_lo, t_hi] of the module docstring (t_hi < t_lo: no landing)."""
    options = options or GuidanceOptions()
    veh = problem.vehicle
    m_res = problem.reserve_mass_kg
    g = float(np.linalg.norm(problem.gravity_m_s2))
    a_max = veh.thrust_max_n / m_res
    dist = float(np.linalg.norm(problem.target_pos_m - problem.initial_pos_m))
    speed0 = float(np.linalg.norm(problem.initial_vel_m_s))
    quad = 0.5 * (g + a_max)
    t_lo = (-speed0 + math.sqrt(speed0**2 + 4.0 * quad * dist)) / (2.0 * quad)
    t_lo = max(t_lo, options.min_time_of_flight_s)
    t_hi = options.max_time_of_flight_s
    alpha_kg_per_n_s = veh.alpha_kg_per_n_s  # propellant burned per newton-second of thrust
    if g > 0.0:
        dv = float(np.linalg.norm(problem.target_vel_m_s - problem.initial_vel_m_s))
        t_hi = min(t_hi, (math.log(veh.wet_mass_kg / m_res) / alpha_kg_per_n_s + dv) / g)
    if veh.thrust_min_n > 0.0:
        t_hi = min(t_hi, (veh.wet_mass_kg - m_res) / (alpha_kg_per_n_s * veh.thrust_min_n))
    return t_lo, t_hi


def boundary_conflict(problem: GuidanceProblem) -> str:
    """A state constraint already broken by the initial or target state (they are enforced at
    every node, the first and last included), as a reason naming it; empty when none."""
    c = problem.constraints
    states = (("initial", problem.initial_vel_m_s), ("target", problem.target_vel_m_s))
    for label, vel in states:
        speed = float(np.linalg.norm(vel))
        if c.max_speed_m_s is not None and speed > c.max_speed_m_s:
            return (f"constraints.max_speed_m_s: {label} speed {speed:.3g} m/s exceeds "
                    f"{c.max_speed_m_s:g} m/s")  # fmt: skip
        if c.max_descent_speed_m_s is not None and -vel[2] > c.max_descent_speed_m_s:
            return (f"constraints.max_descent_speed_m_s: {label} descent speed {-vel[2]:.3g} m/s "
                    f"exceeds {c.max_descent_speed_m_s:g} m/s")  # fmt: skip
    return ""


class _Deadline(Exception):
    pass


class GuidancePlanner:
    """Keeps the built cvxpy problems, keyed by (node count, objective, optional constraints).

    A long-lived service keeps one planner; every request after the first with the same keys only
    writes Parameter values.
    """

    def __init__(self, options: GuidanceOptions | None = None) -> None:
        self.options = options or GuidanceOptions()
        self._cache: dict[tuple[int, Objective, frozenset[str]], LandingSocp] = {}
        self.build_time_s = 0.0  # total time spent building (constructing) cvxpy problems

    @property
    def cached_keys(self) -> list[tuple[int, Objective, frozenset[str]]]:
        return list(self._cache)

    @property
    def cached_problems(self) -> list[LandingSocp]:
        """The built problems (for benchmarks: their build and compile times)."""
        return list(self._cache.values())

    def forget_solver_state(self) -> None:
        """Every built problem solves next as if never solved (builds are kept)."""
        for socp in self._cache.values():
            socp.forget_solver_state()

    def socp(self, n_nodes: int, objective: Objective, optional: frozenset[str]) -> LandingSocp:
        key = (int(n_nodes), objective, frozenset(optional))
        socp = self._cache.get(key)
        if socp is None:
            socp = LandingSocp(*key)
            self._cache[key] = socp
            self.build_time_s += socp.build_time_s
        return socp

    def plan(
        self, problem: GuidanceProblem, options: GuidanceOptions | None = None
    ) -> GuidanceResult:
        """Solve one problem. Never raises: bad input gives INVALID_REQUEST, a crash ERROR."""
        wall0 = time.perf_counter()
        options = options or self.options
        try:
            errors = list(problem.validate()) + options.validate()
        except Exception as exc:  # noqa: BLE001 - a malformed request object
            errors = [f"request: malformed ({type(exc).__name__}: {exc})"]
        if errors:
            return GuidanceResult(
                GuidanceStatus.INVALID_REQUEST, "; ".join(errors),
                solve_time_s=time.perf_counter() - wall0,
            )  # fmt: skip
        try:
            solved = flyable.socp_problem(problem)
        except ProblemError as exc:
            return GuidanceResult(
                GuidanceStatus.INFEASIBLE, str(exc), solve_time_s=time.perf_counter() - wall0
            )
        run = _Run(self, solved, options, wall0)
        try:
            result = with_descent(run.execute(), problem)
        except _Deadline:
            result = GuidanceResult(
                GuidanceStatus.ERROR,
                f"time budget of {options.time_budget_s:g} s exhausted after "
                f"{len(run.probes)} solves",
            )
        except ProblemError as exc:  # a limit known only once t_f is (the final node count)
            result = GuidanceResult(GuidanceStatus.INVALID_REQUEST, str(exc))
        except Exception as exc:  # noqa: BLE001 - the service must keep serving
            result = GuidanceResult(
                GuidanceStatus.ERROR, f"internal error: {type(exc).__name__}: {exc}"
            )
        limits = _active_limits(problem)
        if (
            limits
            and result.status in (GuidanceStatus.INFEASIBLE, GuidanceStatus.MIN_LANDING_ERROR)
            and not result.reason.startswith("constraints.")
        ):
            result.reason += f" (optional limits on: {limits})"
            if result.path is not None:
                result.path = replace(result.path, message=result.reason)
        result.probes = run.probes
        result.solver_time_s = run.solver_time_s
        result.n_builds = len(self._cache) - run.cache_size0
        result.t_f_bracket_s = run.bracket
        result.solve_time_s = time.perf_counter() - wall0
        return result


def with_descent(result: GuidanceResult, problem: GuidanceProblem) -> GuidanceResult:
    """The result of the SOCP (to the gate) completed by the terminal descent of ``problem``."""
    if problem.terminal_descent is None or result.path is None:
        return result
    why = flyable.descent_thrust_problem(problem, float(result.path.mass_kg[-1]))
    if why:
        return GuidanceResult(GuidanceStatus.INFEASIBLE, why)
    path = flyable.append_descent(result.path, problem)
    result.path = path
    result.reason = path.message
    result.t_f_s = path.t_f_s
    result.fuel_kg = path.fuel_kg
    result.final_mass_kg = float(path.mass_kg[-1])
    result.n_nodes = path.n_nodes
    return result


def plan(problem: GuidanceProblem, options: GuidanceOptions | None = None) -> GuidanceResult:
    """One-shot convenience: a fresh :class:`GuidancePlanner` (no cache kept between calls)."""
    return GuidancePlanner(options).plan(problem, options)


class _Run:
    """State of one plan() call."""

    def __init__(
        self, planner: GuidancePlanner, problem: GuidanceProblem, options: GuidanceOptions,
        wall0: float,
    ) -> None:  # fmt: skip
        self.planner = planner
        self.problem = problem
        self.options = options
        self.wall0 = wall0
        self.optional = optional_constraints(problem)
        self.probes: list[Probe] = []
        self.solver_time_s = 0.0
        self.cache_size0 = len(planner._cache)
        self.bracket = (math.nan, math.nan)

    # -- one solve -------------------------------------------------------------------------
    def solve(
        self, t_f_s: float, n_nodes: int, objective: Objective, miss_max_m: float | None = None
    ) -> SocpSolution:
        if time.perf_counter() - self.wall0 > self.options.time_budget_s:
            raise _Deadline
        socp = self.planner.socp(n_nodes, objective, self.optional)
        sol = socp.solve(self.problem, t_f_s, self.options.solver, miss_max_m)
        self.solver_time_s += sol.solver_time_s
        self.probes.append(
            Probe(
                t_f_s=float(t_f_s), status=sol.status, fuel_kg=sol.fuel_kg,
                objective=objective, n_nodes=n_nodes, miss_distance_m=sol.miss_distance_m,
                wall_time_s=sol.wall_time_s, solver_time_s=sol.solver_time_s, solver=sol.solver,
            )
        )  # fmt: skip
        return sol

    # -- the whole procedure ---------------------------------------------------------------
    def execute(self) -> GuidanceResult:
        problem, opt = self.problem, self.options
        conflict = boundary_conflict(problem)
        if conflict:
            return GuidanceResult(GuidanceStatus.INFEASIBLE, conflict)
        if problem.time_of_flight_s is not None:
            return self._fixed(problem.time_of_flight_s)
        t_lo, t_hi = time_of_flight_bracket(problem, opt)
        self.bracket = (t_lo, t_hi)
        if t_hi <= t_lo:
            return GuidanceResult(
                GuidanceStatus.INFEASIBLE,
                f"no time of flight can work: the propellant budget allows at most {t_hi:.3g} s "
                f"but the distance needs at least {t_lo:.3g} s",
            )
        n_s = opt.search_nodes
        grid = np.linspace(t_lo, t_hi, opt.scan_points)
        fuel = self._scan(grid, n_s, Objective.MIN_FUEL)
        if not np.any(np.isfinite(fuel)):
            if not opt.allow_min_landing_error:
                return GuidanceResult(
                    GuidanceStatus.INFEASIBLE,
                    f"no pinpoint landing found for t_f in [{t_lo:.3f}, {t_hi:.3f}] s",
                )
            return self._min_landing_error(grid, n_s)
        t_best = self._refine(grid, fuel, n_s, Objective.MIN_FUEL)
        return self._final_min_fuel(t_best)

    def _fixed(self, t_f: float) -> GuidanceResult:
        n = self.problem.discretisation.nodes_for(t_f)
        self.bracket = (t_f, t_f)
        sol = self.solve(t_f, n, Objective.MIN_FUEL)
        if sol.ok:
            return self._result(sol, GuidanceStatus.OPTIMAL, "pinpoint landing, minimum propellant")
        if sol.status is SolveStatus.ERROR:
            return self._failure(sol, t_f)
        if sol.status is SolveStatus.NOT_TIGHT:
            return GuidanceResult(
                GuidanceStatus.INFEASIBLE,
                f"t_f = {t_f:g} s is too short: only a thrust below thrust_min_n would land "
                f"(lossless gap {sol.lossless_gap:.2g})",
            )
        if not self.options.allow_min_landing_error:
            return GuidanceResult(
                GuidanceStatus.INFEASIBLE, f"no pinpoint landing at t_f = {t_f:g} s"
            )
        return self._mle_final(t_f, n)

    # -- coarse scan and golden-section refinement ----------------------------------------
    def _scan(self, grid: np.ndarray, n: int, objective: Objective) -> np.ndarray:
        values = np.full(grid.shape, np.inf)
        for i, t in enumerate(grid):
            values[i] = self._value(self.solve(float(t), n, objective), objective)
        return values

    @staticmethod
    def _value(sol: SocpSolution, objective: Objective) -> float:
        if not sol.ok:
            return math.inf
        return sol.fuel_kg if objective is Objective.MIN_FUEL else sol.miss_distance_m

    def _refine(self, grid: np.ndarray, values: np.ndarray, n: int, objective: Objective) -> float:
        """Golden-section on the triplet around the best scan point; returns the best t_f."""
        i = int(np.argmin(values))
        fb = float(values[i])
        b = float(grid[i])
        a = float(grid[i - 1]) if i > 0 else b
        c = float(grid[i + 1]) if i + 1 < grid.size else b

        def f(t: float) -> float:
            return self._value(self.solve(t, n, objective), objective)

        tol = self.options.t_f_tolerance_s
        while c - a > tol:
            if c - b > b - a:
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
            if objective is Objective.MIN_MISS and fb <= self.options.miss_zero_m:
                break  # a pinpoint landing exists here; no need to go on
        return b

    # -- final solves ----------------------------------------------------------------------
    def _final_min_fuel(self, t_best: float) -> GuidanceResult:
        tol = self.options.t_f_tolerance_s
        t = t_best
        step = tol
        last = None
        t_hi = self.bracket[1]
        for _ in range(self.options.max_fine_steps + 1):
            n = self.problem.discretisation.nodes_for(t)
            sol = self.solve(t, n, Objective.MIN_FUEL)
            last = sol
            if sol.ok:
                return self._result(
                    sol, GuidanceStatus.OPTIMAL, "pinpoint landing, minimum propellant"
                )
            t, step = t + step, 2.0 * step
            if math.isfinite(t_hi) and t > t_hi:
                break  # beyond the bracket no t_f can land (necessary conditions)
        if self.options.allow_min_landing_error:
            # the coarse grid found a pinpoint landing the final grid does not allow: land as
            # close as the final grid allows at the coarse optimum
            mle = self._mle_final(t_best, self.problem.discretisation.nodes_for(t_best))
            if mle.ok:
                return mle
        return self._failure(last, t_best)

    def _min_landing_error(self, grid: np.ndarray, n_s: int) -> GuidanceResult:
        grid, miss = self._scan_until_feasible(grid, n_s, Objective.MIN_MISS)
        if not np.any(np.isfinite(miss)):
            t_lo, t_hi = self.bracket
            return GuidanceResult(
                GuidanceStatus.INFEASIBLE,
                f"no soft landing at the target altitude for any t_f in [{t_lo:.3f}, {t_hi:.3f}] s "
                f"(searched every {grid[1] - grid[0]:.3g} s; not enough thrust or propellant to "
                "stop)",
            )
        t_best = self._refine(grid, miss, n_s, Objective.MIN_MISS)
        sol = self.solve(t_best, n_s, Objective.MIN_FUEL)
        if sol.ok:  # the pinpoint window was narrower than the scan spacing
            step = float(grid[1] - grid[0])
            lo, hi = max(t_best - step, grid[0]), min(t_best + step, grid[-1])
            fuel = [self._value(self.solve(t, n_s, Objective.MIN_FUEL), Objective.MIN_FUEL)
                    for t in (lo, hi)]  # fmt: skip
            sub = np.array([lo, t_best, hi])
            values = np.array([fuel[0], sol.fuel_kg, fuel[1]])
            return self._final_min_fuel(self._refine(sub, values, n_s, Objective.MIN_FUEL))
        return self._mle_final(t_best, self.problem.discretisation.nodes_for(t_best))

    def _scan_until_feasible(
        self, grid: np.ndarray, n: int, objective: Objective
    ) -> tuple[np.ndarray, np.ndarray]:
        """Scan ``grid``, then halve its spacing (new midpoints only) until a probe is feasible
        or ``options.scan_refinements`` halvings are done. Returns the sorted grid and values."""
        values = self._scan(grid, n, objective)
        for _ in range(self.options.scan_refinements):
            if np.any(np.isfinite(values)):
                break
            mids = 0.5 * (grid[:-1] + grid[1:])
            mid_values = self._scan(mids, n, objective)
            merged = np.empty(grid.size + mids.size)
            merged_values = np.empty_like(merged)
            merged[0::2], merged[1::2] = grid, mids
            merged_values[0::2], merged_values[1::2] = values, mid_values
            grid, values = merged, merged_values
        return grid, values

    def _mle_final(self, t_f: float, n: int) -> GuidanceResult:
        sol = self.solve(t_f, n, Objective.MIN_MISS)
        if sol.status is SolveStatus.NOT_TIGHT:
            # The minimum-miss objective does not price propellant, so among equally close
            # landings the solver may return one with ||u|| < sigma; the minimum-propellant
            # landing within the same miss drives sigma down to ||u|| when a tight one exists.
            fuel_sol = self.solve(
                t_f, n, Objective.MIN_FUEL_WITHIN_MISS,
                miss_max_m=_miss_with_slack(self._miss_of(sol)),
            )  # fmt: skip
            if fuel_sol.ok:
                return self._mle_result(fuel_sol)
        if not sol.ok:
            if sol.status is SolveStatus.ERROR:
                return self._failure(sol, t_f)
            if sol.status is SolveStatus.NOT_TIGHT:
                return GuidanceResult(
                    GuidanceStatus.INFEASIBLE,
                    f"t_f = {t_f:g} s is too short: only a thrust below thrust_min_n would land",
                )
            return GuidanceResult(
                GuidanceStatus.INFEASIBLE,
                f"no soft landing at the target altitude at t_f = {t_f:.3f} s "
                "(not enough thrust or propellant to stop)",
            )
        fuel_sol = self.solve(
            t_f, n, Objective.MIN_FUEL_WITHIN_MISS, miss_max_m=_miss_with_slack(sol.miss_distance_m)
        )
        return self._mle_result(fuel_sol if fuel_sol.ok else sol)

    @staticmethod
    def _miss_of(sol: SocpSolution) -> float:
        """Miss distance of a solved (possibly not tight) solution, from its raw positions."""
        if sol.pos_world_m is None or sol._target_xy is None:
            return math.inf
        return float(np.linalg.norm(sol.pos_world_m[-1, :2] - sol._target_xy))

    def _mle_result(self, sol: SocpSolution) -> GuidanceResult:
        return self._result(
            sol, GuidanceStatus.MIN_LANDING_ERROR,
            f"pinpoint landing impossible; closest landing {sol.miss_distance_m:.3f} m from the "
            "target (Blackmore et al. 2010), then minimum propellant within that distance",
        )  # fmt: skip

    # -- results -------------------------------------------------------------------------
    def _result(self, sol: SocpSolution, status: GuidanceStatus, reason: str) -> GuidanceResult:
        return result_of(sol, status, reason, self.problem.gravity_m_s2)

    def _failure(self, sol: SocpSolution | None, t_f: float) -> GuidanceResult:
        if sol is not None and sol.status is SolveStatus.ERROR:
            return GuidanceResult(
                GuidanceStatus.ERROR, f"solver failure at t_f = {t_f:.3f} s: {sol.note}",
                solver=sol.solver, solver_note=sol.note,
            )  # fmt: skip
        return GuidanceResult(
            GuidanceStatus.INFEASIBLE,
            f"the search found t_f = {t_f:.3f} s on the coarse grid but the final grid stays "
            "infeasible near it",
        )


def result_of(
    sol: SocpSolution, status: GuidanceStatus, reason: str, gravity_m_s2
) -> GuidanceResult:
    """The guidance result of a solved SOCP: its path (with ``gravity_m_s2``) and figures."""
    path = GuidancePath(
        t_s=sol.t_s,
        pos_world_m=sol.pos_world_m,
        vel_world_m_s=sol.vel_world_m_s,
        accel_thrust_m_s2=sol.accel_thrust_m_s2,
        mass_kg=sol.mass_kg,
        sigma_m_s2=sol.sigma_m_s2,
        status=status,
        fuel_kg=sol.fuel_kg,
        message=reason,
        gravity_m_s2=np.array(gravity_m_s2, dtype=float),
    )
    return GuidanceResult(
        status=status,
        reason=reason,
        path=path,
        t_f_s=sol.t_f_s,
        fuel_kg=sol.fuel_kg,
        final_mass_kg=float(sol.mass_kg[-1]),
        miss_distance_m=sol.miss_distance_m,
        n_nodes=sol.n_nodes,
        lossless_gap=sol.lossless_gap,
        solver=sol.solver,
        solver_note=sol.note,
    )
