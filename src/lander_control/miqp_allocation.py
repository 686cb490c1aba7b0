"""Fuel-aware thrust allocation with the on/off rule inside: a mixed-integer QP, solved exactly.

The problem
-----------
The eight thrusts ``T`` give the body wrench through the 6x8 allocation matrix ``A``
(:func:`~lander_control.allocation.allocation_matrix`: force, and torque about the estimated
centre of mass ``C~_b``). The paper's Problem 3 asks for ``A T = w`` and minimises nothing else, so
two null-space directions of ``A`` (all upper thrusters equal; the lower ones alternating) are left
free, and the plant's on/off rule (each thruster off, or within ``[min_on, max]``: the profile's
``thrusters.clip``) is applied afterwards by the plant, which changes the wrench.

Here the allocation minimises, over the set the plant actually applies,

    J(T) = 1/2 |Q(T)|^2 / rho_2^2  +  c sum(T_i) / rho_2  +  R(T)
    subject to  T_i = 0  or  min_on <= T_i <= max           (i = 1..8)

- ``Q(T)`` is eq. (31): ``(A_F T - F~_b, (A_M T - M~_b) / J)``, the residual the paper reports;
- ``sum(T_i)`` is propellant: the plant burns ``alpha`` kilograms per newton-second on every
  thruster, so the propellant of a tick is ``alpha dt sum(T_i)``, linear in ``T``;
- ``R(T) = eps/2 sum_on (((T_i - min_on) / rho_2)^2 + kappa (min_on / rho_2)^2)``, a small
  tie-break: it makes the Hessian definite, splits thrust evenly along the fuel-neutral lower
  alternation, and charges ``eps kappa / 2 (min_on / rho_2)^2`` for each thruster that is on
  (1e-12 on ``gfoldlander``, 5e-10 on ``paper``; 1 N of residual costs 9e-10).

Everything is scaled to order one: the solver works in ``x = T / rho_2`` (``[0, 1]``) and on the
wrench divided by ``rho_2``. With the residual weight fixed at 1, ``c`` is the one real weight. At
the optimum every thruster that is on and not at a bound balances the two: the residual's
component along its own column is ``c rho_2`` newtons (at hover the lift falls short of the
weight by ``c rho_2``: 0.02 N at ``c = 1e-6``). So ``c rho_2`` is the wrench the allocation gives
up at the margin to save propellant, while the null-space waste goes for any ``c > 0``. The
weight also sets a dead band: keeping the four upper thrusters lit at ``min_on`` just to trim a
residual ``r`` (they cancel each other along the null direction) pays off only when
``r > rho_2 sqrt(8 c m)``: 8 N on ``gfoldlander`` at the default ``c = 1e-6``, 38 N on ``paper``,
where that makes the allocation burn 29 kN of opposed thrust for small lateral corrections; on
``paper`` use ``c = 0.01`` (3.8 kN). How the default was chosen is in README (the fuel-aware
allocation).

The on/off rule, exactly
------------------------
The feasible set ``{0} u [m, 1]`` per thruster (``m = min_on / rho_2``) is not convex, so the
problem is a mixed-integer QP. Each thruster gets a second variable ``a_i`` that may only take
the two values 0 and ``m`` (a DAQP binary bound), and two rows

    x_i - a_i >= 0,      x_i - a_i / m <= 0

so ``a_i = 0`` forces ``x_i = 0`` and ``a_i = m`` leaves ``m <= x_i <= 1``. The tie-break is
written ``eps/2 ((x_i - a_i)^2 + kappa a_i^2)``, which equals ``R`` above at every integer point,
so the mixed-integer problem is exactly the one stated. In the relaxation (``0 <= a_i <= m``) the
same term pulls ``a_i`` up towards ``x_i / (1 + kappa)``; with ``kappa`` small, ``a_i`` is integral
(``m``) whenever ``x_i >= m (1 + kappa)`` and fractional when ``0 < x_i < m``, where the rule is
broken: DAQP's branch and bound branches only where it must. Both rows are in units of ``x``, so
DAQP's primal tolerance (1e-6) is a tolerance on thrust, 0.02 N; a binary scaled to {0, 1}
instead puts ``eps m^2`` on the Hessian's diagonal, which DAQP cannot factor accurately for
``gfoldlander``. (The obvious exact alternative, a term on the binary that vanishes at both of
its values, leaves it fractional for every thruster that is on: about 80 nodes a tick instead of
3 on a recorded ``gfoldlander`` episode.) DAQP solves to global optimality (relative and
absolute sub-optimality tolerances zero); the tests check it against enumerating all 256 on/off
patterns with an independent QP solver, on both shipped profiles.

``gfoldlander`` (``min_on = 0.05 rho_1``) usually needs no branch: a thruster is only off-limits
below 349 N (the median tick is one node; one in ten needs seven or more, where a small lateral
force meets that minimum). ``paper`` (``min_on = rho_1 = 7.28 kN``) is harder: four lower
thrusters at their minimum lift more than the vehicle weighs and an upper thruster cannot make a
small lateral force alone, so the optimum is often a diagonal pair below and two or four upper
thrusters trimming against each other; the tree is larger (see ``bench/bench_control.py``).

Solving a tick
--------------
Most ticks need no branch and bound. There are only 256 on/off patterns, and for each one the best
thrusts are a convex box QP whose optimal value is a convex function of the wrench. Per pattern the
allocator keeps a feasible point (an upper bound on that value) and lower bounds that hold for every
wrench (a supporting plane, the exact quadratic outside the pattern's range, a halfspace bound along
its last residual), refreshed whenever the pattern is solved
(:mod:`lander_control.miqp_certificate`, compiled with numba). A tick solves the previous tick's
optimal pattern first, whose cost is the incumbent, then exactly only the patterns whose lower bound
lies below it (lowest first, each by an active-set method from its own last working set) and stops
when no pattern left can beat the incumbent. That is a proof of global optimality over all 256
patterns, to ``PRUNE_TOLERANCE`` in ``J`` (1e-15; 1 N of residual is about 1e-9), not a heuristic.
On the recorded ``table2-2`` episodes of the benchmark the median tick solves one pattern QP (the
previous optimum's) and one tick in a hundred eleven or more: a wrench that moves fast leaves more
patterns whose bounds are below the incumbent. A pattern QP that does not finish within
``PATTERN_QP_ITERATION_LIMIT`` iterations sends the tick to DAQP's branch and bound (below), which
finds the same optimum. The bounds hold for any wrench; :meth:`MiqpAllocator.reset` returns them to
their set-up state only so that an episode's answers, among equal-cost patterns, do not depend on
the episodes flown before it. ``pattern_bounds=False`` solves every tick by the branch and bound
(the benchmark compares the two).

DAQP's branch and bound
-----------------------
The DAQP workspace is built once (the matrices are constant per vehicle) and each tick only
updates the linear term ``f = -A^T w / rho_2 + c``; DAQP keeps its factorisation and starts from the
last active set. Optionally (``incumbent=True``) the previous tick's on/off pattern is re-solved as
a plain QP first and its cost is passed as DAQP's ``fval_bound``, which prunes every branch that
cannot beat it; if the bound was too tight the tree is searched again without it, so the answer is
the same either way. The controller leaves it off: on the benchmark it saves nodes but not time.
On ``paper`` the tree is large (19 nodes a tick on average, 43 at most, about 3 us each in DAQP),
which is why the pattern bounds come first.

Failure
-------
A pattern QP that does not finish is not a failure (the tick goes to DAQP). From DAQP, any exit
flag other than optimal, a non-finite answer, or one that breaks the on/off rule by more than the
solver's tolerance is reported as ``success = False`` with the reason; the controller
counts it and falls back to its failure policy (the closest reachable wrench by bounded least
squares, which the plant then clips, or the previous command). Out-of-reach wrenches are not
failures here: the residual is a cost, not a constraint, so they give the closest wrench the
on/off rule allows.
"""

from __future__ import annotations

from dataclasses import dataclass

import daqp
import numpy as np

from lander_control.allocation import AllocationResult, ThrustAllocator
from lander_control.config import ControllerConfig
from lander_core.profile import ClipRule

#: DAQP's exit flags (its documented values); only OPTIMAL is a success.
DAQP_EXIT_OPTIMAL = 1
DAQP_EXIT_MESSAGES = {
    1: "optimal",
    2: "soft optimal",
    -1: "infeasible",
    -2: "cycling",
    -3: "unbounded",
    -4: "iteration limit",
    -5: "non-convex",
    -6: "overdetermined initial active set",
}
#: DAQP's constraint sense flag of a binary constraint (at its lower or its upper bound).
_SENSE_BINARY = 16
_INF = 1e30
#: Scaled thrust a solution may sit outside its bounds by (DAQP's primal tolerance is 1e-6).
_SNAP_TOLERANCE = 1e-5
#: kappa of the tie-break: per-thruster "on" charge relative to eps (see the module docstring).
ON_CHARGE_RATIO = 0.1
#: Patterns whose lower bound is within this of the incumbent are not solved (units of J; 1 N of
#: residual is about 1e-9): the answer is optimal to this, far below the solvers' own tolerances.
PRUNE_TOLERANCE = 1e-15
#: Active-set iterations a pattern QP may take before the tick goes to DAQP's branch and bound.
PATTERN_QP_ITERATION_LIMIT = 100


@dataclass(frozen=True)
class MiqpResult(AllocationResult):
    nodes: int = 0  # branch-and-bound nodes DAQP explored (0: the pattern bounds decided)
    on: np.ndarray | None = None  # (8,) bool: which thrusters are on (None on failure)
    qp_solves: int = 0  # pattern QPs the bounds left to solve (miqp_certificate)


def _optimal_result(
    thrust_n: np.ndarray, iterations: int, residual_n: float, on: np.ndarray, qp_solves: int
) -> MiqpResult:
    """``MiqpResult(...)`` of an optimal tick, filled directly: the frozen dataclass's generated
    ``__init__`` (one ``object.__setattr__`` per field) costs more than the tick's solve."""
    result = object.__new__(MiqpResult)
    result.__dict__.update(
        thrust_n=thrust_n,
        success=True,
        status=DAQP_EXIT_OPTIMAL,
        message="optimal",
        iterations=iterations,
        residual_n=residual_n,
        nodes=0,
        on=on,
        qp_solves=qp_solves,
    )
    return result


class MiqpAllocator(ThrustAllocator):
    """Fuel + residual allocation over the plant's on/off set: kept pattern bounds, then DAQP.

    Offers the interface of :class:`ThrustAllocator` (``solve``, ``solve_bounded_lsq``,
    ``residual_n``, ``initial_guess_n``); ``solve`` returns thrusts that the plant's clip leaves
    unchanged. ``incumbent`` applies to the branch-and-bound path; ``pattern_bounds=False`` uses
    that path on every tick (the module docstring has both). The first allocator of a process
    loads the compiled code (under a second; the first ever on a machine compiles it: 5-7 s).
    """

    def __init__(
        self,
        matrix: np.ndarray,
        clip: ClipRule,
        torque_norm_m: float,
        config: ControllerConfig,
        *,
        incumbent: bool = False,
        pattern_bounds: bool = True,
    ):
        super().__init__(matrix, clip.max_n, torque_norm_m, config)
        if not 0.0 <= clip.min_on_n < clip.max_n:
            raise ValueError(
                f"thrusters.clip: need 0 <= min_on_n < max_n, got {clip.min_on_n}, {clip.max_n}"
            )
        self.clip = clip
        self.fuel_weight = float(config.miqp_fuel_weight)
        self.regularisation = float(config.miqp_regularisation)
        self.incumbent = bool(incumbent)
        self.min_on_n = float(clip.min_on_n)
        self._m = self.min_on_n / self.max_thrust_n  # scaled minimum
        self._h0 = self._a.T @ self._a  # residual Hessian in x = T / rho_2
        # the wrench (N, N m) to the scaled target b = S w / rho_2, and to -A_s^T b
        self._b_of_w = self._row_scale / self.max_thrust_n
        self._grad_of_w = self._a_t * self._b_of_w
        self._lo_n = self.min_on_n if self._m > 0.0 else 0.0
        self._f = np.zeros(16 if self._m > 0.0 else 8)
        self._previous_on: np.ndarray | None = None
        self._model = self._build_model()
        self._pattern_model = self._build_pattern_model() if self.incumbent else None
        #: pattern QP iterations per pattern (0: every tick by DAQP's branch and bound)
        self._qp_iteration_limit = PATTERN_QP_ITERATION_LIMIT if pattern_bounds else 0
        self._bounds = self._build_pattern_bounds() if self._m > 0.0 and pattern_bounds else None

    # -- set-up --------------------------------------------------------------------------------
    def _build_model(self) -> daqp.Model:
        eps, m = self.regularisation, self._m
        eye = np.eye(8)
        model = daqp.Model()
        if m == 0.0:  # no on/off rule: a plain box-constrained QP
            exit_flag, _ = model.setup(
                self._h0 + eps * eye, self._f, np.zeros((0, 8)), np.ones(8), np.zeros(8)
            )
        else:
            # variables (x, a), a_i in {0, m}; rows x - a >= 0 and x - a / m <= 0, both in units
            # of x so that DAQP's primal tolerance is a tolerance on thrust; tie-break
            # eps/2 ((x - a)^2 + kappa a^2)
            h = np.block(
                [
                    [self._h0 + eps * eye, -eps * eye],
                    [-eps * eye, eps * (1.0 + ON_CHARGE_RATIO) * eye],
                ]
            )
            rows = np.block([[eye, -eye], [eye, -eye / m]])
            upper = np.concatenate([np.ones(8), np.full(8, m), np.full(8, _INF), np.zeros(8)])
            lower = np.concatenate([np.zeros(8), np.zeros(8), np.zeros(8), np.full(8, -_INF)])
            sense = np.zeros(32, dtype=np.intc)
            sense[8:16] = _SENSE_BINARY
            exit_flag, _ = model.setup(h, self._f, rows, upper, lower, sense)
        if exit_flag < 0:
            raise ValueError(f"allocation QP set-up failed (DAQP flag {exit_flag})")
        return model

    def _build_pattern_model(self) -> daqp.Model:
        model = daqp.Model()
        exit_flag, _ = model.setup(
            self._h0 + self.regularisation * np.eye(8),
            np.zeros(8),
            np.zeros((0, 8)),
            np.ones(8),
            np.zeros(8),
        )
        if exit_flag < 0:
            raise ValueError(f"allocation pattern QP set-up failed (DAQP flag {exit_flag})")
        return model

    def _build_pattern_bounds(self):
        """The kept bounds of :mod:`~lander_control.miqp_certificate`, first filled at b = 0."""
        from lander_control import miqp_certificate as mc  # numba: only when miqp is chosen

        self._tick = mc.solve_tick
        a = np.ascontiguousarray(self._a)
        h = self._h0 + self.regularisation * np.eye(8)
        consts = [
            self.fuel_weight,
            self.regularisation,
            self._m,
            ON_CHARGE_RATIO,
            PRUNE_TOLERANCE,
            self.max_thrust_n,
            self.min_on_n,
        ]
        self._cons = np.concatenate([a.ravel(), h.ravel(), self._b_of_w, consts])
        bounds, state = mc.initial_bounds(self._m)
        self._perp, n_perp = mc.complements(a)
        self._ints = np.zeros(mc.INTS_SIZE, dtype=np.int64)
        self._ints[mc.OFF_N_PERP : mc.OFF_N_PERP + mc.N_PATTERNS] = n_perp
        self._n_perp = self._ints[mc.OFF_N_PERP : mc.OFF_N_PERP + mc.N_PATTERNS]
        self._info = self._ints[mc.OFF_INFO : mc.OFF_INFO + 4]
        self._out = np.empty(9)
        # read-only, so a result can hold a view of its row
        self._on_table = np.array(
            [[(s >> i) & 1 == 1 for i in range(8)] for s in range(mc.N_PATTERNS)]
        )
        self._on_table.flags.writeable = False
        self._exit_optimal = mc.EXIT_OPTIMAL
        # every pattern solved once (this also compiles or loads the compiled code)
        flag = self._tick(
            np.zeros(6),
            self._cons,
            self._perp,
            bounds,
            state,
            self._ints,
            self._out,
            PATTERN_QP_ITERATION_LIMIT,
        )
        if flag != mc.EXIT_OPTIMAL:
            raise ValueError(f"allocation pattern bounds: set-up solve failed (flag {flag})")
        self._initial = (bounds.copy(), state.copy(), self._info.copy())
        self._state = state
        return bounds

    # -- cost ----------------------------------------------------------------------------------
    def objective(self, thrust_n: np.ndarray, wrench: np.ndarray) -> float:
        """J of the module docstring for these thrusts (scaled units), straight from its terms."""
        x = np.asarray(thrust_n, dtype=float) / self.max_thrust_n
        r = self._a @ x - self._row_scale * np.asarray(wrench, dtype=float) / self.max_thrust_n
        on = x > 0.0
        m = self._m
        tie = np.sum(((x - m) ** 2 + ON_CHARGE_RATIO * m * m)[on])
        return (
            0.5 * float(r @ r) + self.fuel_weight * float(x.sum()) + 0.5 * self.regularisation * tie
        )

    def _linear_term(self, wrench: np.ndarray) -> np.ndarray:
        return self.fuel_weight - self._grad_of_w @ wrench

    def _pattern_bound(self, fx: np.ndarray, on: np.ndarray) -> float:
        """Cost of the best thrusts with exactly ``on`` thrusters on (+inf if that QP fails)."""
        m, eps = self._m, self.regularisation
        onf = on.astype(float)
        model = self._pattern_model
        model.update(f=fx - eps * m * onf, bupper=onf, blower=m * onf)
        _, fval, flag, _ = model.solve()
        if flag != DAQP_EXIT_OPTIMAL:
            return np.inf
        return fval + 0.5 * eps * (1.0 + ON_CHARGE_RATIO) * m * m * float(onf.sum())

    # -- public --------------------------------------------------------------------------------
    def solve(self, wrench: np.ndarray, warm_start_n: np.ndarray | None = None) -> MiqpResult:
        """The exact minimiser of J for the (6,) body wrench (force N, torque N m) about ``C~_b``.

        ``warm_start_n`` is accepted for the interface; the warm start is the kept pattern bounds
        (and on the branch-and-bound path DAQP's own workspace).
        """
        # contiguous float64, the one signature the compiled tick has (which reads six numbers)
        wrench = np.ascontiguousarray(wrench, dtype=float)
        if wrench.shape != (6,):
            raise ValueError(f"wrench must have shape (6,), got {wrench.shape}")
        if self._bounds is not None and self._qp_iteration_limit > 0:
            info = self._info
            flag = self._tick(
                wrench,
                self._cons,
                self._perp,
                self._bounds,
                self._state,
                self._ints,
                self._out,
                self._qp_iteration_limit,
            )
            if flag == self._exit_optimal:
                self._previous_on = on = self._on_table[info[0]]
                out = self._out
                return _optimal_result(
                    out[:8].copy(), int(info[2]), float(out[8]), on, int(info[1])
                )
            # a pattern QP did not finish: this tick by DAQP's branch and bound
        return self._solve_bnb(wrench)

    def _solve_bnb(self, wrench: np.ndarray) -> MiqpResult:
        """The same optimum by DAQP's branch and bound over the binaries (the reference path)."""
        fx = self._linear_term(wrench)
        m = self._m
        self._f[:8] = fx
        model = self._model
        bounded = False
        if self.incumbent and m > 0.0 and self._previous_on is not None:
            bound = self._pattern_bound(fx, self._previous_on)
            if np.isfinite(bound):
                model.settings = {"fval_bound": bound + 1e-12 + 1e-9 * abs(bound)}
                bounded = True
        model.update(f=self._f)
        x, _, flag, info = model.solve()
        nodes, iterations = int(info["nodes"]), int(info["iterations"])
        if bounded:
            model.settings = {"fval_bound": _INF}
            if flag != DAQP_EXIT_OPTIMAL:  # the bound pruned everything: search without it
                x, _, flag, info = model.solve()
                nodes += int(info["nodes"])
                iterations += int(info["iterations"])
        return self._result(x, flag, nodes, iterations, wrench)

    def _result(
        self, sol: np.ndarray, flag: int, nodes: int, iterations: int, wrench: np.ndarray
    ) -> MiqpResult:
        m, rho, lo, tol = self._m, self.max_thrust_n, self._lo_n, _SNAP_TOLERANCE
        values = sol.tolist()  # eight numbers: a plain loop is cheaper than numpy calls here
        xs = values[:8]
        ons = [a > 0.5 * m for a in values[8:]] if m > 0.0 else [x > tol for x in xs]
        thrust: list[float] = []
        rule = True  # the on/off rule up to the solver's tolerance (a NaN fails it)
        for x, is_on in zip(xs, ons, strict=True):
            if is_on:
                rule = rule and (m - tol <= x <= 1.0 + tol)
                thrust.append(min(max(x * rho, lo), rho))
            else:
                rule = rule and abs(x) <= tol
                thrust.append(0.0)
        if flag != DAQP_EXIT_OPTIMAL or not rule:
            self._previous_on = None
            if flag == DAQP_EXIT_OPTIMAL:
                message = "solution breaks the on/off rule beyond tolerance"
            else:
                message = DAQP_EXIT_MESSAGES.get(flag, f"DAQP exit flag {flag}")
            return MiqpResult(
                thrust_n=sol[:8] * rho,
                success=False,
                status=int(flag),
                message=message,
                iterations=iterations,
                residual_n=float("nan"),
                nodes=nodes,
            )
        on = np.array(ons)
        self._previous_on = on
        thrust_n = np.array(thrust)
        r = self._a @ thrust_n - self._row_scale * wrench
        return MiqpResult(
            thrust_n=thrust_n,
            success=True,
            status=DAQP_EXIT_OPTIMAL,
            message="optimal",
            iterations=iterations,
            residual_n=float(np.sqrt(r @ r)),  # eq. (31), in newtons
            nodes=nodes,
            on=on,
        )

    def reset(self) -> None:
        """A new episode: forget the previous on/off pattern and return to the set-up bounds.

        The kept bounds hold for any wrench, so this is not needed for exactness; it makes an
        episode's answers independent of the episodes before it (among equal-cost patterns).
        """
        self._previous_on = None
        if self._bounds is not None:
            bounds, state, info = self._initial
            self._bounds[...] = bounds
            self._state[...] = state
            self._info[...] = info
