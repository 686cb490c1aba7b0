"""The convexified landing problem (paper Problem 2) as one DPP-compliant cvxpy problem.

Built once per (node count, objective, set of optional constraints); a solve only writes
``Parameter.value``s, so cvxpy reuses its canonicalisation.

Scaling (every variable of order one)
    Time is normalised by t_f (tau = t / t_f in [0, 1]), so the node spacing h = 1 / (N - 1) is a
    constant of the build and t_f enters only through parameter values. Positions are measured
    from the target in units of the distance to go D, velocities in units of D / t_f, thrust
    accelerations in units of a_ref = rho_2 / m_wet. The one coefficient this leaves in the
    dynamics, ``c_acc = a_ref t_f**2 / D``, is a scalar Parameter. Log-mass is
    ``z = ln(m / m_wet)``, which starts at 0.

Discretisation (first-order hold)
    u and sigma are piecewise linear between nodes. Position and velocity are integrated exactly
    for that thrust profile and constant gravity::

        v[k+1] = v[k] + h/2 (u[k] + u[k+1]) + h g
        r[k+1] = r[k] + h v[k] + h^2/6 (2 u[k] + u[k+1]) + h^2/2 g

    (written here unscaled; in scaled units u is multiplied by c_acc).

    and log-mass by the trapezoid rule, exact for linear sigma (eq. 18)::

        z[k+1] = z[k] - c_mass h/2 (sigma[k] + sigma[k+1]),   c_mass = alpha t_f a_ref

Constraints at every node 0..N-1, the first and last included: the cone ||u|| <= sigma (17);
the thrust bounds (15) with z0(t) = ln(max(m_wet - alpha rho_2 t, m_reserve) / m_wet); the mass
bounds (16) z0(t) <= z <= ln((m_wet - alpha rho_1 t) / m_wet); the altitude floor (20); the
reserve (19) at the last node; boundary conditions (10)-(13).

Thrust bounds in DPP form. The slack is carried as a throttle ``k = sigma / mu2(t)`` with the
per-node parameter mu2 = rho_2 e^{-z0(t)} (so sigma = mu2 * k appears in the cone and the mass
flow as parameter times variable). With w = z - z0(t), eq. 15 becomes two constraints whose only
parameters are an offset and one scalar:

    upper:  k <= 1 - w
    lower:  1 - w + w^2 / 2 <= (rho_2 / rho_1) k        (the quadratic in eta, expanded at z0)

This keeps three per-node parameter vectors (z0, the upper mass bound, mu2) instead of seven,
which matters because cvxpy's first canonicalisation for ECOS grows with (variables x
parameters). Optional: glide slope (elevation angle above the
horizontal, apex at the landing point r[N-1]), maximum speed, descent-speed limit (21),
vertical-acceleration limit (22) and thrust pointing.

Thrust pointing (Açıkmeşe, Carson and Blackmore 2013, IEEE TCST 21(6)). The angle of u from
n = -g / |g| (+Z in every shipped problem) stays within theta: n^T u >= ||u|| cos(theta),
convexified with the slack as ``n^T u >= sigma cos(theta)``, which implies the original since
||u|| <= sigma, and equals it wherever the relaxation is tight (checked by the lossless gap). In
scaled units ``sigma = mu2 * throttle``, and DPP forbids a product of two parameters on a
variable, so the constraint carries the per-node parameter ``cos_tilt_mu2 = cos(theta) mu2``:
``n^T u >= cos_tilt_mu2 * throttle``. Both sides are linear between nodes (first-order hold),
so the cone holds along the whole path, not only at the nodes.

Lateral thrust rate. The thrust acceleration's part across ``n`` changes by at most
``j dt`` between nodes (``||P (u[k+1] - u[k])|| <= j t_f h``, ``P = I - n n^T`` a parameter, so
the build stays DPP) and is zero at the first and last node: a vehicle that steers by tilting its
main thrust turns at a bounded rate, and is released and lands upright (a re-plan in flight
starts instead from the lateral thrust flown then, ``problem.initial_thrust_accel_m_s2``). Lossless
convexification is not proven with this constraint; the lossless gap of every solution is checked
as for the others.

Arrival acceleration. When the problem fixes the acceleration on arrival (the gate of a terminal
descent: zero), the last node's thrust is ``u[N-1] = a_target - g``, so the path joins what
follows it without a step in thrust.

Objectives (:class:`Objective`): minimum propellant (maximise z[N-1]); minimum landing error (the
horizontal distance from r[N-1] to the target, with the altitude and velocity still fixed:
Blackmore, Açıkmeşe and Scharf 2010, their Problem 3); minimum propellant within a given landing
error (their Problem 4).
"""

from __future__ import annotations

import enum
import math
import time
import warnings
from dataclasses import dataclass

import cvxpy as cp
import numpy as np

from lander_guidance.ecos_direct import EcosDirect
from lander_guidance.problem import GuidanceProblem
from lander_guidance.qoco_direct import QocoDirect

#: Optional constraints that change the structure of the cvxpy problem.
#: "min_thrust" is the lower thrust bound of eq. 15, present unless thrust_min_n is 0.
OPTIONAL_CONSTRAINTS = (
    "min_thrust", "glide_slope", "max_speed", "max_descent_speed", "max_vertical_accel",
    "max_thrust_tilt", "max_lateral_jerk", "target_accel",
)  # fmt: skip

#: cvxpy canonicalisation backend; "SCIPY" compiles these problems faster than the default.
CANON_BACKEND = "SCIPY"

#: Masses below this fraction of the reserve mass are never used inside a logarithm.
_MASS_FLOOR_FRACTION = 0.5


class Objective(enum.Enum):
    MIN_FUEL = "min_fuel"
    MIN_MISS = "min_miss"
    MIN_FUEL_WITHIN_MISS = "min_fuel_within_miss"


class SolveStatus(enum.Enum):
    OPTIMAL = "optimal"
    INFEASIBLE = "infeasible"
    #: solved, but ||u|| < sigma somewhere: the relaxed optimum does not fly the real vehicle
    #: (happens at a fixed t_f shorter than the shortest flyable one, where the relaxation lets
    #: the thrust drop below rho_1). Treated as infeasible by the search.
    NOT_TIGHT = "not_tight"
    ERROR = "error"


@dataclass(frozen=True)
class SolverSettings:
    """Solver order and limits. The first solver is tried first; the others are fallbacks.

    The default order is the reference path. "QOCO" runs QOCO on the compiled data with its
    setup kept between solves (``qoco_direct``); it cannot certify infeasibility, so a list
    that starts with it needs a fallback that can (ECOS).
    """

    solvers: tuple[str, ...] = ("ECOS", "CLARABEL")
    max_iters: int = 200  # ECOS
    clarabel_max_iter: int = 200
    abstol: float = 1e-7
    reltol: float = 1e-7
    feastol: float = 1e-7
    #: ECOS "close to optimal" is accepted when its residuals and gap are below this.
    accept_inaccurate: float = 1e-6
    #: a solution whose lossless gap max (sigma - ||u||) / sigma exceeds this is NOT_TIGHT
    max_lossless_gap: float = 1e-3
    #: QOCO: a feasible landing SOCP converges in 12-20 iterations; an infeasible one never does
    qoco_max_iters: int = 40
    qoco_max_ir_iters: int = 0  # iterative refinement steps per KKT solve
    #: QOCO's static regularisation of the KKT matrix's first block (None: QOCO's, 1e-13)
    qoco_static_reg: float | None = None


@dataclass(frozen=True)
class Scales:
    """Units of the scaled variables, for one (problem, t_f)."""

    t_f_s: float
    accel_m_s2: float
    pos_m: float

    @property
    def vel_m_s(self) -> float:
        return self.pos_m / self.t_f_s

    @property
    def c_acc(self) -> float:
        """Scaled acceleration to scaled position per tau**2: a_ref t_f**2 / D."""
        return self.accel_m_s2 * self.t_f_s**2 / self.pos_m


@dataclass
class SocpSolution:
    """Outcome of one solve, in SI units. Arrays are None unless ``status`` is OPTIMAL."""

    status: SolveStatus
    t_f_s: float
    n_nodes: int
    objective: Objective
    solver: str = ""
    note: str = ""  # fallbacks taken, inaccurate statuses seen
    solver_time_s: float = 0.0  # the solvers' own setup + solve times, all attempts summed
    wall_time_s: float = 0.0  # parameter writing + cvxpy + solver + unpacking
    t_s: np.ndarray | None = None
    pos_world_m: np.ndarray | None = None
    vel_world_m_s: np.ndarray | None = None
    accel_thrust_m_s2: np.ndarray | None = None
    mass_kg: np.ndarray | None = None
    sigma_m_s2: np.ndarray | None = None

    @property
    def ok(self) -> bool:
        return self.status is SolveStatus.OPTIMAL

    @property
    def fuel_kg(self) -> float:
        return float(self.mass_kg[0] - self.mass_kg[-1]) if self.ok else math.nan

    @property
    def miss_distance_m(self) -> float:
        """Horizontal distance of the landing point from the target; NaN when not solved."""
        if not self.ok:
            return math.nan
        return float(np.linalg.norm(self.pos_world_m[-1, :2] - self._target_xy))

    @property
    def lossless_gap(self) -> float:
        """max over nodes of (sigma - ||u||) / sigma; 0 when the relaxation is tight."""
        if self.sigma_m_s2 is None:
            return math.nan
        norm_u = np.linalg.norm(self.accel_thrust_m_s2, axis=1)
        sigma = np.maximum(self.sigma_m_s2, 1e-12)
        return float(np.max((sigma - norm_u) / sigma))

    _target_xy: np.ndarray | None = None


def scales_for(problem: GuidanceProblem, t_f_s: float) -> Scales:
    veh = problem.vehicle
    a_thrust = veh.thrust_max_n / veh.wet_mass_kg
    dist = float(
        np.linalg.norm(problem.initial_pos_m - problem.target_pos_m)
        + np.linalg.norm(problem.initial_vel_m_s) * t_f_s
        + np.linalg.norm(problem.target_vel_m_s) * t_f_s
    )
    return Scales(t_f_s=t_f_s, accel_m_s2=a_thrust, pos_m=max(dist, 1.0))


class LandingSocp:
    """One cvxpy problem for a fixed node count, objective and set of optional constraints."""

    def __init__(
        self,
        n_nodes: int,
        objective: Objective = Objective.MIN_FUEL,
        optional: frozenset[str] = frozenset({"min_thrust"}),
    ) -> None:
        if n_nodes < 3:
            raise ValueError(f"n_nodes: must be >= 3, got {n_nodes}")
        unknown = set(optional) - set(OPTIONAL_CONSTRAINTS)
        if unknown:
            raise ValueError(f"optional: unknown constraint(s) {sorted(unknown)}")
        t0 = time.perf_counter()
        self.n_nodes = n = int(n_nodes)
        self.objective = objective
        self.optional = frozenset(optional)
        h = 1.0 / (n - 1)

        r = cp.Variable((n, 3), name="r")
        v = cp.Variable((n, 3), name="v")
        u = cp.Variable((n, 3), name="u")
        z = cp.Variable(n, name="z")
        k = cp.Variable(n, name="throttle")  # sigma / (rho_2 / m_lo(t)), about 0.3 ... 1
        self._vars = {"r": r, "v": v, "u": u, "z": z, "throttle": k}

        par = self._par = {
            "r0": cp.Parameter(3, name="r0"),
            "v0": cp.Parameter(3, name="v0"),
            "vt": cp.Parameter(3, name="vt"),
            "g": cp.Parameter(3, name="g"),
            "c_acc": cp.Parameter(nonneg=True, name="c_acc"),
            "inv_c_mass": cp.Parameter(nonneg=True, name="inv_c_mass"),
            "z_lo": cp.Parameter(n, name="z_lo"),
            "z_hi": cp.Parameter(n, name="z_hi"),
            "mu2": cp.Parameter(n, nonneg=True, name="mu2"),
            "z_res": cp.Parameter(name="z_res"),
        }
        s = cp.multiply(par["mu2"], k)  # sigma, scaled
        w = z - par["z_lo"]  # eta - eta_0(t) of eq. 15
        g_row = cp.reshape(par["g"], (1, 3), order="C")
        c_acc = par["c_acc"]
        cons = [
            r[0] == par["r0"],
            v[0] == par["v0"],
            z[0] == 0.0,
            v[n - 1] == par["vt"],
            # dynamics (14), first-order hold on u, exact integration
            v[1:]
            == v[:-1] + (h / 2.0) * c_acc * (u[:-1] + u[1:]) + h * np.ones((n - 1, 1)) @ g_row,
            r[1:]
            == r[:-1]
            + h * v[:-1]
            + (h * h / 6.0) * c_acc * (2.0 * u[:-1] + u[1:])
            + (h * h / 2.0) * np.ones((n - 1, 1)) @ g_row,
            # mass flow (18), trapezoidal
            # (divided by c_mass so that no parameter multiplies the parametric sigma)
            par["inv_c_mass"] * (z[1:] - z[:-1]) == -(h / 2.0) * (s[:-1] + s[1:]),
            # cone (17)
            cp.norm(u, 2, axis=1) <= s,
            # upper thrust bound (15): sigma <= mu_2 (1 - w)
            k <= 1.0 - w,
            # mass bounds (16) and reserve (19)
            z >= par["z_lo"],
            z <= par["z_hi"],
            z[n - 1] >= par["z_res"],
            # altitude floor (20): positions are measured from the target
            r[:, 2] >= 0.0,
        ]
        if objective is Objective.MIN_FUEL:
            cons.append(r[n - 1] == 0.0)
            cost = -z[n - 1]
        else:
            cons.append(r[n - 1, 2] == 0.0)
            miss = cp.norm(r[n - 1, 0:2], 2)
            if objective is Objective.MIN_MISS:
                cost = miss
            else:
                par["miss_max"] = cp.Parameter(nonneg=True, name="miss_max")
                cons.append(miss <= par["miss_max"])
                cost = -z[n - 1]
        if "min_thrust" in self.optional:
            # lower thrust bound (15): mu_1 (1 - w + w^2 / 2) <= sigma, i.e. with
            # mu_1 = (rho_1 / rho_2) mu_2: 1 - w + w^2 / 2 <= (rho_2 / rho_1) throttle
            par["inv_ratio"] = cp.Parameter(nonneg=True, name="inv_ratio")
            cons.append(1.0 - w + 0.5 * cp.square(w) <= par["inv_ratio"] * k)
        if "glide_slope" in self.optional:
            par["tan_gs"] = cp.Parameter(nonneg=True, name="tan_gs")
            rel = r - np.ones((n, 1)) @ cp.reshape(r[n - 1], (1, 3), order="C")
            cons.append(par["tan_gs"] * cp.norm(rel[:, 0:2], 2, axis=1) <= rel[:, 2])
        if "max_speed" in self.optional:
            par["v_max"] = cp.Parameter(nonneg=True, name="v_max")
            cons.append(cp.norm(v, 2, axis=1) <= par["v_max"])
        if "max_descent_speed" in self.optional:
            par["v_desc"] = cp.Parameter(nonneg=True, name="v_desc")
            cons.append(-v[:, 2] <= par["v_desc"])
        if "max_vertical_accel" in self.optional:
            par["az_max"] = cp.Parameter(nonneg=True, name="az_max")
            par["gz_acc"] = cp.Parameter(name="gz_acc")  # g_z in thrust-acceleration units
            cons.append(cp.abs(u[:, 2] + par["gz_acc"]) <= par["az_max"])
        if "max_thrust_tilt" in self.optional:
            # thrust pointing: n^T u >= cos(theta) sigma, sigma = mu2 * throttle
            par["n_up"] = cp.Parameter(3, name="n_up")  # -g / |g|
            par["cos_tilt_mu2"] = cp.Parameter(n, nonneg=True, name="cos_tilt_mu2")
            cons.append(u @ par["n_up"] >= cp.multiply(par["cos_tilt_mu2"], k))
        if "max_lateral_jerk" in self.optional:
            # lateral part of u: rate-limited between nodes, zero at the end and at the start
            # (a re-plan in flight: the lateral thrust flown now)
            par["lateral"] = cp.Parameter((3, 3), name="lateral")  # I - n n^T
            par["du_lat"] = cp.Parameter(nonneg=True, name="du_lat")  # j t_f h / a_ref
            par["u_lat0"] = cp.Parameter(3, name="u_lat0")  # P u_0 / a_ref
            u_lat = u @ par["lateral"]
            cons += [
                cp.norm(u_lat[1:] - u_lat[:-1], 2, axis=1) <= par["du_lat"],
                u_lat[0] == par["u_lat0"],
                u_lat[n - 1] == 0.0,
            ]
        if "target_accel" in self.optional:
            par["u_end"] = cp.Parameter(3, name="u_end")  # (a_target - g) / a_ref
            cons.append(u[n - 1] == par["u_end"])

        self.problem = cp.Problem(cp.Minimize(cost), cons)
        if not self.problem.is_dpp():  # a construction bug, never a user error
            raise RuntimeError("landing SOCP is not DPP")
        self.build_time_s = time.perf_counter() - t0
        self._ecos: EcosDirect | bool | None = None  # False: direct path unavailable
        self._qoco: QocoDirect | bool | None = None  # False: direct path unavailable
        self._x: dict[int, np.ndarray] = {}
        self.n_solves = 0
        #: cvxpy's canonicalisation at the first solve (wall minus solver time of that solve)
        self.compile_time_s = math.nan
        self._target_xy = np.zeros(2)

    def is_dpp(self) -> bool:
        return self.problem.is_dpp()

    # ----------------------------------------------------------------------------------------
    def set_parameters(
        self, problem: GuidanceProblem, t_f_s: float, miss_max_m: float | None = None
    ) -> Scales | None:
        """Write every Parameter for ``problem`` at ``t_f_s``.

        Returns the scales, or None when the minimum thrust alone burns more than the propellant
        budget over ``t_f_s`` (infeasible without solving).
        """
        n = self.n_nodes
        veh = problem.vehicle
        wanted = optional_constraints(problem)
        if wanted != self.optional:
            raise ValueError(
                f"optional: this problem needs {sorted(wanted)}, the build has "
                f"{sorted(self.optional)}"
            )
        sc = scales_for(problem, t_f_s)
        a, vel, pos = sc.accel_m_s2, sc.vel_m_s, sc.pos_m
        m_wet = veh.wet_mass_kg
        m_res = problem.reserve_mass_kg
        alpha = veh.alpha_kg_per_n_s
        t = np.linspace(0.0, t_f_s, n)
        m_hi = m_wet - alpha * veh.thrust_min_n * t
        if m_hi[-1] < m_res:
            return None
        m_lo = np.maximum(m_wet - alpha * veh.thrust_max_n * t, m_res)
        z_lo = np.log(m_lo / m_wet)
        z_hi = np.log(np.maximum(m_hi, _MASS_FLOOR_FRACTION * m_res) / m_wet)
        mu2 = veh.thrust_max_n / m_lo / a
        p: dict[str, object] = {}
        p["r0"] = (problem.initial_pos_m - problem.target_pos_m) / pos
        p["v0"] = problem.initial_vel_m_s / vel
        p["vt"] = problem.target_vel_m_s / vel
        p["g"] = problem.gravity_m_s2 * t_f_s**2 / pos
        p["c_acc"] = sc.c_acc
        p["inv_c_mass"] = 1.0 / (alpha * t_f_s * a)
        p["z_lo"] = z_lo
        p["z_hi"] = z_hi
        p["mu2"] = mu2
        if "min_thrust" in self.optional:
            p["inv_ratio"] = veh.thrust_max_n / veh.thrust_min_n
        p["z_res"] = math.log(m_res / m_wet)
        cons = problem.constraints
        if "glide_slope" in self.optional:
            p["tan_gs"] = math.tan(math.radians(cons.glide_slope_deg))
        if "max_speed" in self.optional:
            p["v_max"] = cons.max_speed_m_s / vel
        if "max_descent_speed" in self.optional:
            p["v_desc"] = cons.max_descent_speed_m_s / vel
        if "max_vertical_accel" in self.optional:
            p["az_max"] = cons.max_vertical_accel_m_s2 / a
            p["gz_acc"] = problem.gravity_m_s2[2] / a
        if "max_thrust_tilt" in self.optional:
            p["n_up"] = thrust_up_direction(problem)
            p["cos_tilt_mu2"] = math.cos(math.radians(cons.max_thrust_tilt_deg)) * mu2
        if "max_lateral_jerk" in self.optional:
            up = thrust_up_direction(problem)
            p["lateral"] = np.eye(3) - np.outer(up, up)
            p["du_lat"] = cons.max_lateral_jerk_m_s3 * t_f_s / (n - 1) / a
            u0 = problem.initial_thrust_accel_m_s2
            p["u_lat0"] = np.zeros(3) if u0 is None else p["lateral"] @ u0 / a
        if "target_accel" in self.optional:
            p["u_end"] = (problem.target_accel_m_s2 - problem.gravity_m_s2) / a
        if self.objective is Objective.MIN_FUEL_WITHIN_MISS:
            if miss_max_m is None:
                raise ValueError("miss_max_m: required for MIN_FUEL_WITHIN_MISS")
            p["miss_max"] = max(miss_max_m, 0.0) / pos
        self._write(p)
        self._target_xy = problem.target_pos_m[:2].copy()
        return sc

    def _write(self, values: dict[str, object]) -> None:
        """Set Parameter values. cvxpy checks a value's shape and sign on assignment, which
        costs about a millisecond per solve here; a value with the shape and sign the
        Parameter already accepted is stored without that check (the same checks, in numpy)."""
        for name, value in values.items():
            param = self._par[name]
            arr = np.asarray(value, dtype=float)
            if (
                param.value is None
                or arr.shape != param.shape
                or not np.all(np.isfinite(arr))
                or (param.is_nonneg() and np.any(arr < 0.0))
            ):
                param.value = arr  # cvxpy's validation: raises for a wrong shape or sign
            else:
                param.save_value(arr)

    def solve(
        self,
        problem: GuidanceProblem,
        t_f_s: float,
        settings: SolverSettings | None = None,
        miss_max_m: float | None = None,
    ) -> SocpSolution:
        """Solve at ``t_f_s``; never raises for a solver failure (status ERROR instead)."""
        settings = settings or SolverSettings()
        wall0 = time.perf_counter()
        out = SocpSolution(SolveStatus.ERROR, t_f_s, self.n_nodes, self.objective)
        out._target_xy = problem.target_pos_m[:2].copy()
        sc = self.set_parameters(problem, t_f_s, miss_max_m)
        if sc is None:
            out.status = SolveStatus.INFEASIBLE
            out.note = "minimum thrust alone exceeds the propellant budget"
            out.wall_time_s = time.perf_counter() - wall0
            return out
        notes = []
        status = ""
        for name in settings.solvers:
            first = self.n_solves == 0
            t_run = time.perf_counter()
            status, solver_time, note = self._run(name, settings)
            if first:
                self.compile_time_s = time.perf_counter() - t_run - solver_time
            out.solver_time_s += solver_time
            self.n_solves += 1
            out.solver = name
            if note:
                notes.append(note)
            if status == cp.OPTIMAL:
                break
            if status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE):
                out.status = SolveStatus.INFEASIBLE
                if status == cp.INFEASIBLE_INACCURATE:
                    notes.append(f"{name}: infeasible_inaccurate")
                break
            notes.append(f"{name}: {status}")
        if status == cp.OPTIMAL and out.solver != settings.solvers[0]:
            notes.append(f"solved by {out.solver} fallback")
        out.note = "; ".join(notes)
        if status == cp.OPTIMAL:
            self._unpack(out, problem, sc)
            if (
                out.ok
                and problem.vehicle.thrust_min_n > 0.0
                and out.lossless_gap > settings.max_lossless_gap
            ):
                out.status = SolveStatus.NOT_TIGHT
                notes.append(f"lossless gap {out.lossless_gap:.2e}: relaxation not tight")
                out.note = "; ".join(notes)
        out.wall_time_s = time.perf_counter() - wall0
        return out

    def _run(self, name: str, settings: SolverSettings) -> tuple[str, float, str]:
        """One solver attempt: (cvxpy-style status, solver time, note)."""
        if name == "ECOS":
            return self._run_ecos(settings)
        if name == "QOCO":
            return self._run_qoco(settings)
        kwargs: dict[str, object] = {}
        if name == "CLARABEL":
            kwargs = dict(max_iter=settings.clarabel_max_iter, tol_gap_abs=settings.abstol,
                          tol_gap_rel=settings.reltol, tol_feas=settings.feastol)  # fmt: skip
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)  # "solution may be inaccurate"
                self.problem.solve(
                    solver=name, warm_start=False, canon_backend=CANON_BACKEND, **kwargs
                )
        except (cp.SolverError, ArithmeticError, ValueError) as exc:
            return f"solver error ({type(exc).__name__}: {exc})", 0.0, ""
        stats = self.problem.solver_stats
        t_solver = (stats.solve_time or 0.0) + (stats.setup_time or 0.0)
        status = self.problem.status
        if status == cp.OPTIMAL:
            self._x = {v.id: v.value for v in self._vars.values()}
        return status, t_solver, ""

    def _run_cvxpy_ecos(self, opts: dict[str, object]) -> tuple[str, float, str]:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)
                self.problem.solve(solver="ECOS", canon_backend=CANON_BACKEND, **opts)
        except (cp.SolverError, ArithmeticError, ValueError) as exc:
            return f"solver error ({type(exc).__name__}: {exc})", 0.0, ""
        stats = self.problem.solver_stats
        status = self.problem.status
        if status == cp.OPTIMAL:
            self._x = {v.id: v.value for v in self._vars.values()}
        return status, (stats.solve_time or 0.0) + (stats.setup_time or 0.0), ""

    def _run_ecos(self, settings: SolverSettings) -> tuple[str, float, str]:
        opts = dict(max_iters=settings.max_iters, abstol=settings.abstol,
                    reltol=settings.reltol, feastol=settings.feastol)  # fmt: skip
        if self._ecos is None:
            try:
                self._ecos = EcosDirect(self.problem, CANON_BACKEND)
            except Exception:  # noqa: BLE001 - cvxpy internals changed: use cvxpy's own path
                self._ecos = False
        if self._ecos is False:
            return self._run_cvxpy_ecos(opts)
        status, t_solver, note, values = self._ecos.run(opts, settings.accept_inaccurate)
        if values is not None:
            self._x = values
        return status, t_solver, note

    def forget_solver_state(self) -> None:
        """Solve as if never solved before (:meth:`QocoDirect.forget`); the build stays."""
        if isinstance(self._qoco, QocoDirect):
            self._qoco.forget()

    def _run_qoco(self, settings: SolverSettings) -> tuple[str, float, str]:
        opts = dict(max_iters=settings.qoco_max_iters, abstol=settings.abstol,
                    reltol=settings.reltol, max_ir_iters=settings.qoco_max_ir_iters)  # fmt: skip
        if settings.qoco_static_reg is not None:
            opts["kkt_static_reg_P"] = settings.qoco_static_reg
        if self._qoco is None:
            try:
                self._qoco = QocoDirect(self.problem, CANON_BACKEND)
            except Exception:  # noqa: BLE001 - cvxpy internals changed: no direct QOCO path
                self._qoco = False
        if self._qoco is False:
            return "solver unavailable (QOCO direct path could not be built)", 0.0, ""
        status, t_solver, note, values = self._qoco.run(opts, settings.accept_inaccurate)
        if values is not None:
            self._x = values
        return status, t_solver, note

    def _unpack(self, out: SocpSolution, problem: GuidanceProblem, sc: Scales) -> None:
        values = {k: self._x.get(v.id) for k, v in self._vars.items()}
        if any(val is None or not np.all(np.isfinite(val)) for val in values.values()):
            out.status = SolveStatus.ERROR
            out.note = (out.note + "; " if out.note else "") + "solver returned no finite values"
            return
        out.status = SolveStatus.OPTIMAL
        out.t_s = np.linspace(0.0, sc.t_f_s, self.n_nodes)
        out.pos_world_m = problem.target_pos_m + sc.pos_m * values["r"]
        out.vel_world_m_s = sc.vel_m_s * values["v"]
        out.accel_thrust_m_s2 = sc.accel_m_s2 * values["u"]
        out.mass_kg = problem.vehicle.wet_mass_kg * np.exp(values["z"])
        out.sigma_m_s2 = sc.accel_m_s2 * self._par["mu2"].value * values["throttle"]


def optional_constraints(problem: GuidanceProblem) -> frozenset[str]:
    """The optional constraints a problem switches on."""
    c = problem.constraints
    flags = {
        "min_thrust": problem.vehicle.thrust_min_n > 0.0,
        "glide_slope": c.glide_slope_deg is not None,
        "max_speed": c.max_speed_m_s is not None,
        "max_descent_speed": c.max_descent_speed_m_s is not None,
        "max_vertical_accel": c.max_vertical_accel_m_s2 is not None,
        "max_thrust_tilt": c.max_thrust_tilt_deg is not None,
        "max_lateral_jerk": c.max_lateral_jerk_m_s3 is not None,
        "target_accel": problem.target_accel_m_s2 is not None,
    }
    return frozenset(k for k, on in flags.items() if on)


def thrust_up_direction(problem: GuidanceProblem) -> np.ndarray:
    """Axis of the thrust-pointing cone: -g / |g|, or +Z when there is no gravity."""
    g = np.asarray(problem.gravity_m_s2, dtype=float)
    norm = float(np.linalg.norm(g))
    return -g / norm if norm > 0.0 else np.array([0.0, 0.0, 1.0])


def thrust_tilt_deg(accel_thrust_m_s2: np.ndarray, up: np.ndarray | None = None) -> np.ndarray:
    """Angle of each thrust vector (rows of an (N, 3) array) from ``up`` (+Z), in degrees."""
    up = np.array([0.0, 0.0, 1.0]) if up is None else np.asarray(up, dtype=float)
    u = np.asarray(accel_thrust_m_s2, dtype=float)
    norm = np.maximum(np.linalg.norm(u, axis=1), 1e-300)
    return np.degrees(np.arccos(np.clip(u @ up / norm, -1.0, 1.0)))
