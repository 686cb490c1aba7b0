"""The guidance problem (the paper's Problem 2) as plain data, and the rule for what is left out.

A problem is read from a scenario or problem file by :mod:`lander_core.scenario` (the one parser
of those files), or from a ``PlanPath`` request by :mod:`lander_msgs_py.convert`; both go through
:func:`build_problem`, so a value left out is filled the same way everywhere:

* the vehicle: the one given, else the vehicle profile's;
* gravity: the one given, else the profile's, else :data:`PAPER_GRAVITY_M_S2`;
* the propellant fraction lambda (eq. 19): the one given, else the profile's, else
  :data:`PAPER_MAX_PROPELLANT_FRACTION`;
* the node rate: the one given, else :data:`PAPER_NODES_PER_SECOND`.

Thrust bounds are bounds on the norm of the TOTAL thrust (rho_1, rho_2 of the paper). Alpha is the
propellant mass burned per newton-second of thrust, so ``m_dot = -alpha * ||F||``. The world frame
has Z up; the ground is the plane ``z = target_pos_m[2]`` (altitude floor, eq. 20).

Two options shape a plan for flight (both off unless given):

* ``constraints.thrust_margin`` (a fraction m): the total thrust of the plan stays inside the band
  the lower thrusters can give while holding torque balance about the controller's centre of mass
  estimate, narrowed by m at both ends, ``[(1 + m) b_min, (1 - m) b_max]``, and inside the
  vehicle's rated bounds ``[rho_1, rho_2]`` (:func:`plan_thrust_bounds_n`). The balanced band
  ``[b_min, b_max]`` comes from the profile's thruster geometry and clip rule
  (:func:`balanced_lower_thrust_n`); a vehicle given by numbers alone has none, and asking for a
  margin then is an error.
* ``terminal_descent`` (:class:`TerminalDescent`): the plan ends straight down at a constant low
  speed, from a gate ``gate_height_m`` above the target (the guidance plans to the gate and
  appends the vertical segment).

Construction never rejects values, so a caller (the service node) can build a problem from a
request and ask :meth:`GuidanceProblem.validate` for the list of bad fields; each section's rules
live in its dataclass (``errors()``) and the file parser applies the same ones.

What validation refuses and what the planner answers
    Validation refuses, naming the field, what no time of flight could make a landing problem:
    a value of the wrong type, not finite or out of its range; a start below the ground or on
    the target; gravity that does not point down (the model's ground is the plane
    ``z = target_pos_m[2]`` and its altitude floor is taken along Z, so gravity with no negative
    Z component, upward, horizontal or none, has no meaning here; tilted gravity is planned for,
    the thrust cone following -g); and the resource limits below, checked before any solver
    work. Whether a valid vehicle can reach the target (enough thrust against its weight,
    a minimum thrust that lets it descend, enough propellant, a target close enough) depends on
    the dynamics, the time of flight and the target velocity together, and is the planner's to
    find: it answers INFEASIBLE (or MIN_LANDING_ERROR) with the reason. A maximum thrust below
    the weight, for one, still meets a target velocity that is fast enough downward.

Resource limits (a solve's cost grows faster than its node count: on a 2-core machine about 0.1 s
at 200 nodes, 4 s at 1,000 and 47 s at 2,000)
    * :data:`MAX_NODES`: the node count of one solve;
    * :data:`MAX_NODES_PER_SECOND`: the node rate;
    * :data:`MAX_TIME_OF_FLIGHT_S`: a fixed time of flight.
    A searched time of flight whose final grid would exceed :data:`MAX_NODES` is refused when the
    planner reaches it (:meth:`Discretisation.nodes_for` raises), before anything is built.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from lander_core.profile import VehicleProfile, gravity_error
from lander_core.validate import ConfigError, shown

#: Nodes per second of flight in the paper (section 6.1, "15 frames/s").
PAPER_NODES_PER_SECOND = 15.0

#: Gravity of the paper (section 6.1), for a problem that names neither gravity nor a profile.
PAPER_GRAVITY_M_S2 = (0.0, 0.0, -9.81)

#: Largest planned propellant fraction lambda of eq. 19 (the paper: <= 0.7), for a problem that
#: names neither lambda nor a profile.
PAPER_MAX_PROPELLANT_FRACTION = 0.7

#: Most nodes of one solve (see the module docstring for what a solve costs).
MAX_NODES = 1000

#: Highest node rate, nodes per second of flight (the paper: 15).
MAX_NODES_PER_SECOND = 100.0

#: Longest fixed time of flight, s (the planner's search bracket is capped the same).
MAX_TIME_OF_FLIGHT_S = 600.0

#: Bad problem input: the same class as every other configuration error, so a caller catching
#: one catches both.
ProblemError = ConfigError


def _is_finite_number(value: Any) -> bool:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        return False
    return math.isfinite(float(value))


def _vec3(value: Any) -> np.ndarray:
    try:
        arr = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        arr = np.full(3, np.nan)
    arr.setflags(write=False)
    return arr


def balanced_lower_thrust_n(profile: VehicleProfile) -> tuple[float, float]:
    """Smallest and largest total thrust (N) the lower thrusters give with zero torque about the
    controller's centre of mass estimate ``C~_b``, each thruster off or within the clip rule's
    ``[min_on_n, max_n]`` (all off excluded).

    One linear programme per on/off pattern of the lower set (``2^n - 1`` patterns): minimise and
    maximise ``sum(T_i)`` subject to ``sum((kappa_i - C~_b) x xi_i T_i) = 0``. With the shipped
    geometry (four thrusters on the corners of a rectangle centred under ``C~_b``, all along
    +Z) the answer is ``[2 min_on, 4 max]``: two diagonal thrusters at equal thrust balance.
    """
    th = profile.thrusters
    arms = th.lower_positions_body_m - np.asarray(profile.body.com_estimate_body_m, dtype=float)
    torque_per_n = np.cross(arms, th.lower_directions_body).T  # (3, n)
    band = _balanced_band(
        tuple(map(tuple, torque_per_n.tolist())), float(th.clip.min_on_n), float(th.clip.max_n)
    )
    if band is None:
        raise ConfigError(
            f"profile {profile.name!r}.thrusters.lower: no on/off pattern balances the torque"
        )
    return band


@functools.lru_cache(maxsize=16)
def _balanced_band(
    torque_per_n: tuple[tuple[float, ...], ...], lo: float, hi: float
) -> tuple[float, float] | None:
    from scipy.optimize import linprog

    a_eq = np.array(torque_per_n)
    n = a_eq.shape[1]
    best_min, best_max = math.inf, -math.inf
    for pattern in range(1, 2**n):
        bounds = [(lo, hi) if (pattern >> i) & 1 else (0.0, 0.0) for i in range(n)]
        for sign in (1.0, -1.0):
            res = linprog(
                sign * np.ones(n), A_eq=a_eq, b_eq=np.zeros(3), bounds=bounds, method="highs"
            )
            if res.status == 0:
                total = float(np.sum(res.x))
                best_min, best_max = min(best_min, total), max(best_max, total)
    return (best_min, best_max) if math.isfinite(best_min) else None


@dataclass(frozen=True)
class Vehicle:
    """What the guidance needs of a vehicle. Thrust bounds apply to the total thrust norm.

    ``balanced_thrust_*_n`` is the band of :func:`balanced_lower_thrust_n`, known only for a
    vehicle built from a profile (``None`` otherwise).
    """

    dry_mass_kg: float
    wet_mass_kg: float  # initial mass, propellant included
    thrust_min_n: float  # rho_1
    thrust_max_n: float  # rho_2
    alpha_kg_per_n_s: float  # propellant per newton-second
    balanced_thrust_min_n: float | None = None
    balanced_thrust_max_n: float | None = None

    #: The fields a file's inline ``vehicle`` section and a request give.
    GIVEN_KEYS = ("dry_mass_kg", "wet_mass_kg", "thrust_min_n", "thrust_max_n", "alpha_kg_per_n_s")

    @classmethod
    def from_profile(cls, profile: VehicleProfile) -> Vehicle:
        b_min, b_max = balanced_lower_thrust_n(profile)
        return cls(
            dry_mass_kg=profile.body.dry_mass_kg,
            wet_mass_kg=profile.wet_mass_kg,
            thrust_min_n=profile.guidance.thrust_min_n,
            thrust_max_n=profile.guidance.thrust_max_n,
            alpha_kg_per_n_s=profile.propellant.alpha_kg_per_n_s,
            balanced_thrust_min_n=b_min,
            balanced_thrust_max_n=b_max,
        )

    @property
    def propellant_kg(self) -> float:
        return self.wet_mass_kg - self.dry_mass_kg

    def errors(self) -> list[str]:
        """Every bad field as ``"vehicle.KEY: what is wrong"``; empty when valid."""
        errors: list[str] = []
        positive = ("dry_mass_kg", "wet_mass_kg", "thrust_max_n", "alpha_kg_per_n_s")
        for key in (*positive, "thrust_min_n"):
            value = getattr(self, key)
            if not _is_finite_number(value):
                errors.append(f"vehicle.{key}: must be a finite number, got {shown(value)}")
            elif key in positive and value <= 0.0:
                errors.append(f"vehicle.{key}: must be > 0, got {value:g}")
            elif key == "thrust_min_n" and value < 0.0:
                errors.append(f"vehicle.thrust_min_n: must be >= 0, got {value:g}")
        if not errors:
            if self.thrust_min_n >= self.thrust_max_n:
                errors.append(
                    f"vehicle.thrust_min_n: must be < thrust_max_n ({self.thrust_max_n:g}), "
                    f"got {self.thrust_min_n:g}"
                )
            if self.wet_mass_kg <= self.dry_mass_kg:
                errors.append(
                    f"vehicle.wet_mass_kg: must be > dry_mass_kg ({self.dry_mass_kg:g}), "
                    f"got {self.wet_mass_kg:g}"
                )
        return errors


@dataclass(frozen=True)
class PathConstraints:
    """State constraints. ``None`` switches an optional one off.

    ``max_propellant_fraction`` is ``None`` only in a scenario that leaves it to the vehicle
    profile; :func:`build_problem` fills it in, and a problem needs a number.
    """

    max_propellant_fraction: float | None = PAPER_MAX_PROPELLANT_FRACTION  # lambda of eq. 19
    glide_slope_deg: float | None = None  # elevation above horizontal, apex at the landing point
    max_speed_m_s: float | None = None  # ||v|| <= this at every node
    max_descent_speed_m_s: float | None = None  # -v_z <= this (eq. 21)
    max_vertical_accel_m_s2: float | None = None  # |u_z + g_z| <= this (eq. 22)
    #: thrust-pointing cone: the angle of u from -g (+Z) stays within this, in (0, 90] degrees
    #: (Açıkmeşe, Carson and Blackmore 2013)
    max_thrust_tilt_deg: float | None = None
    #: the thrust acceleration's horizontal part changes at most this fast (m/s^3) and is zero at
    #: the first and last node: a vehicle steering by tilt turns at a bounded rate and is released
    #: and lands upright
    max_lateral_jerk_m_s3: float | None = None
    #: fraction of the lower thrusters' balanced band kept free for feedback, in [0, 0.5)
    #: (:func:`plan_thrust_bounds_n`)
    thrust_margin: float | None = None

    @classmethod
    def keys(cls) -> tuple[str, ...]:
        """The keys of a file's ``constraints`` section (the field names)."""
        return tuple(cls.__dataclass_fields__)

    def errors(self, *, need_propellant_fraction: bool = True) -> list[str]:
        """Every bad value as ``"constraints.KEY: what is wrong"``; empty when valid."""
        errors: list[str] = []
        lam = self.max_propellant_fraction
        if not (lam is None and not need_propellant_fraction) and (
            not _is_finite_number(lam) or not 0.0 < lam <= 1.0
        ):
            errors.append(
                f"constraints.max_propellant_fraction: must be in (0, 1], got {shown(lam)}"
            )
        for key in (
            "max_speed_m_s", "max_descent_speed_m_s", "max_vertical_accel_m_s2",
            "max_lateral_jerk_m_s3",
        ):  # fmt: skip
            value = getattr(self, key)
            if value is not None and (not _is_finite_number(value) or value <= 0.0):
                errors.append(f"constraints.{key}: must be > 0 or null, got {shown(value)}")
        gs = self.glide_slope_deg
        if gs is not None and (not _is_finite_number(gs) or not 0.0 <= gs < 90.0):
            errors.append(
                f"constraints.glide_slope_deg: must be in [0, 90) or null, got {shown(gs)}"
            )
        tilt = self.max_thrust_tilt_deg
        if tilt is not None and (not _is_finite_number(tilt) or not 0.0 < tilt <= 90.0):
            errors.append(
                f"constraints.max_thrust_tilt_deg: must be in (0, 90] or null, got {shown(tilt)}"
            )
        margin = self.thrust_margin
        if margin is not None and (not _is_finite_number(margin) or not 0.0 <= margin < 0.5):
            errors.append(f"constraints.thrust_margin: must be in [0, 0.5) or null, got {margin!r}")
        return errors


@dataclass(frozen=True)
class TerminalDescent:
    """The plan's last metres: straight down (along g) at ``speed_m_s`` from a gate
    ``gate_height_m`` above the target, for ``gate_height_m / speed_m_s`` seconds."""

    gate_height_m: float
    speed_m_s: float

    @classmethod
    def keys(cls) -> tuple[str, ...]:
        """The keys of a file's ``terminal_descent`` section (the field names)."""
        return tuple(cls.__dataclass_fields__)

    @property
    def duration_s(self) -> float:
        return self.gate_height_m / self.speed_m_s

    def errors(self) -> list[str]:
        """Every bad value as ``"terminal_descent.KEY: what is wrong"``; empty when valid."""
        errors = []
        for key in self.keys():
            value = getattr(self, key)
            if not _is_finite_number(value) or value <= 0.0:
                errors.append(f"terminal_descent.{key}: must be > 0, got {value!r}")
        return errors


@dataclass(frozen=True)
class Discretisation:
    """Node rate (``nodes_per_second``) or a fixed node count (``n_nodes`` wins when given)."""

    nodes_per_second: float = PAPER_NODES_PER_SECOND
    n_nodes: int | None = None

    @classmethod
    def keys(cls) -> tuple[str, ...]:
        """The keys of a file's ``discretisation`` section (the field names)."""
        return tuple(cls.__dataclass_fields__)

    def nodes_for(self, t_f_s: float) -> int:
        """Node count of the final solve at ``t_f_s``: ``n_nodes`` or ``ceil(rate * t_f) + 1``.

        Raises :class:`ProblemError` naming the rate when that is more than :data:`MAX_NODES`.
        """
        if self.n_nodes is not None:
            return int(self.n_nodes)
        wanted = self.nodes_per_second * t_f_s
        if not wanted < MAX_NODES:  # also NaN
            raise ProblemError(
                f"discretisation.nodes_per_second: {self.nodes_per_second:g} nodes/s at "
                f"t_f = {t_f_s:g} s needs more than the limit of {MAX_NODES} nodes"
            )
        return max(int(math.ceil(wanted - 1e-9)) + 1, 3)

    def errors(self) -> list[str]:
        """Every bad value as ``"discretisation.KEY: what is wrong"``; empty when valid."""
        errors: list[str] = []
        rate = self.nodes_per_second
        if not _is_finite_number(rate) or not 0.0 < rate <= MAX_NODES_PER_SECOND:
            errors.append(
                f"discretisation.nodes_per_second: must be in (0, {MAX_NODES_PER_SECOND:g}], "
                f"got {shown(rate)}"
            )
        n = self.n_nodes
        if n is not None and (isinstance(n, bool) or not isinstance(n, (int, np.integer))
                              or not 3 <= n <= MAX_NODES):  # fmt: skip
            errors.append(
                f"discretisation.n_nodes: must be an integer in [3, {MAX_NODES}] or null, "
                f"got {shown(n)}"
            )
        return errors


def time_of_flight_errors(t_f_s: Any) -> list[str]:
    """``time_of_flight_s`` is null (searched) or seconds in (0, :data:`MAX_TIME_OF_FLIGHT_S`]."""
    if t_f_s is not None and (
        not _is_finite_number(t_f_s) or not 0.0 < t_f_s <= MAX_TIME_OF_FLIGHT_S
    ):
        return [
            f"time_of_flight_s: must be in (0, {MAX_TIME_OF_FLIGHT_S:g}] or null, "
            f"got {shown(t_f_s)}"
        ]
    return []


#: Vector attributes of :class:`GuidanceProblem` and the file key each one comes from.
_VECTOR_FIELDS = {
    "gravity_m_s2": "gravity_m_s2",
    "initial_pos_m": "initial.position_m",
    "initial_vel_m_s": "initial.velocity_m_s",
    "target_pos_m": "target.position_m",
    "target_vel_m_s": "target.velocity_m_s",
}


@dataclass(frozen=True)
class GuidanceProblem:
    """One landing request, all inputs explicit (world frame, Z up, SI units)."""

    gravity_m_s2: np.ndarray
    vehicle: Vehicle
    initial_pos_m: np.ndarray
    initial_vel_m_s: np.ndarray
    target_pos_m: np.ndarray
    target_vel_m_s: np.ndarray = field(default_factory=lambda: np.zeros(3))
    constraints: PathConstraints = field(default_factory=PathConstraints)
    discretisation: Discretisation = field(default_factory=Discretisation)
    time_of_flight_s: float | None = None  # fixed t_f (no search) when given
    name: str = ""
    #: the plan ends with this vertical descent (None: it ends at the target at target_vel_m_s)
    terminal_descent: TerminalDescent | None = None
    #: the acceleration on arrival (the thrust is then ``target_accel - g``); None: free. Set by
    #: the guidance for the gate of a terminal descent (zero: hover), not read from files.
    target_accel_m_s2: np.ndarray | None = None
    #: with ``max_lateral_jerk_m_s3``: the thrust acceleration whose horizontal part the first
    #: node starts from (None: zero, released upright). Set by a re-plan in flight (the thrust
    #: flown now), not read from files.
    initial_thrust_accel_m_s2: np.ndarray | None = None

    def __post_init__(self) -> None:
        for key in _VECTOR_FIELDS:
            object.__setattr__(self, key, _vec3(getattr(self, key)))
        for key in ("target_accel_m_s2", "initial_thrust_accel_m_s2"):
            if getattr(self, key) is not None:
                object.__setattr__(self, key, _vec3(getattr(self, key)))

    @property
    def reserve_mass_kg(self) -> float:
        """Lowest planned final mass, eq. 19: m_dry + (1 - lambda) m_prop,0."""
        lam = self.constraints.max_propellant_fraction
        return self.vehicle.dry_mass_kg + (1.0 - lam) * self.vehicle.propellant_kg

    def validate(self) -> list[str]:
        """Every problem found, each as ``"field: what is wrong"``; empty when valid."""
        errors: list[str] = []
        for key, label in _VECTOR_FIELDS.items():
            arr = getattr(self, key)
            if arr.shape != (3,):
                errors.append(f"{label}: expected 3 numbers, got {arr.size}")
            elif not np.all(np.isfinite(arr)):
                errors.append(f"{label}: all values must be finite, got {arr.tolist()}")
        if not errors:
            gravity = gravity_error(self.gravity_m_s2)
            if gravity:
                errors.append(f"gravity_m_s2: {gravity}")
        for key in ("target_accel_m_s2", "initial_thrust_accel_m_s2"):
            accel = getattr(self, key)
            if accel is not None and (accel.shape != (3,) or not np.all(np.isfinite(accel))):
                errors.append(f"{key}: expected 3 finite numbers, got {shown(accel.tolist())}")
        errors += self.vehicle.errors()
        errors += self.constraints.errors()
        errors += self.discretisation.errors()
        errors += time_of_flight_errors(self.time_of_flight_s)
        if not errors and self.time_of_flight_s is not None:
            try:
                self.discretisation.nodes_for(self.time_of_flight_s)
            except ProblemError as exc:
                errors.append(str(exc))
        if self.terminal_descent is not None:
            errors += self.terminal_descent.errors()
        if not errors and self.constraints.thrust_margin is not None:
            errors += _margin_errors(self)
        if (
            not errors
            and np.all(self.initial_pos_m == self.target_pos_m)
            and np.all(self.initial_vel_m_s == self.target_vel_m_s)
        ):
            errors.append("initial.position_m: equals the target; nothing to plan")
        if not errors and self.initial_pos_m[2] < self.target_pos_m[2]:
            errors.append(
                f"initial.position_m: z = {self.initial_pos_m[2]:g} lies below the target "
                f"altitude {self.target_pos_m[2]:g} (altitude floor, eq. 20)"
            )
        return errors

    def plan_thrust_bounds_n(self) -> tuple[float, float]:
        """The total-thrust bounds the plan keeps to: :func:`plan_thrust_bounds_n`."""
        return plan_thrust_bounds_n(self.vehicle, self.constraints.thrust_margin)

    def check(self) -> GuidanceProblem:
        """Return self, or raise :class:`ProblemError` naming the first bad field."""
        errors = self.validate()
        if errors:
            raise ProblemError(errors[0])
        return self


def plan_thrust_bounds_n(vehicle: Vehicle, margin: float | None) -> tuple[float, float]:
    """``[max(rho_1, (1 + m) b_min), min(rho_2, (1 - m) b_max)]`` for a margin m, with
    ``[b_min, b_max]`` the vehicle's balanced lower-thruster band; the rated ``[rho_1, rho_2]``
    when ``margin`` is None. Raises :class:`ConfigError` when the vehicle has no balanced band."""
    if margin is None:
        return vehicle.thrust_min_n, vehicle.thrust_max_n
    if vehicle.balanced_thrust_min_n is None or vehicle.balanced_thrust_max_n is None:
        raise ConfigError(
            "constraints.thrust_margin: needs the thruster geometry of a vehicle profile (this "
            "vehicle is given by its numbers alone)"
        )
    lo = max(vehicle.thrust_min_n, (1.0 + margin) * vehicle.balanced_thrust_min_n)
    hi = min(vehicle.thrust_max_n, (1.0 - margin) * vehicle.balanced_thrust_max_n)
    return lo, hi


def _margin_errors(problem: GuidanceProblem) -> list[str]:
    try:
        lo, hi = problem.plan_thrust_bounds_n()
    except ConfigError as exc:
        return [str(exc)]
    if lo >= hi:
        return [
            f"constraints.thrust_margin: leaves no thrust band ({lo:g} N to {hi:g} N) within the "
            "vehicle's rated bounds"
        ]
    return []


def build_problem(
    *,
    vehicle: Vehicle | None,
    profile: VehicleProfile | None,
    gravity_m_s2: Any | None,
    initial_pos_m: Any,
    initial_vel_m_s: Any,
    target_pos_m: Any,
    target_vel_m_s: Any,
    constraints: PathConstraints,
    discretisation: Discretisation,
    time_of_flight_s: float | None,
    name: str = "",
    terminal_descent: TerminalDescent | None = None,
) -> GuidanceProblem:
    """A problem with what is left out (``None``) filled by the rule of the module docstring.

    ``vehicle`` and ``profile`` are exclusive: the vehicle comes from one of them.
    Raises :class:`~lander_core.validate.ConfigError` when both or neither are given.
    """
    if vehicle is not None and profile is not None:
        raise ConfigError("vehicle: given twice (inline and by the profile); give one")
    if vehicle is None:
        if profile is None:
            raise ConfigError("vehicle: missing (and no profile named)")
        vehicle = Vehicle.from_profile(profile)
    if gravity_m_s2 is None:
        gravity_m_s2 = profile.gravity_m_s2 if profile is not None else PAPER_GRAVITY_M_S2
    if constraints.max_propellant_fraction is None:
        lam = (
            profile.guidance.max_propellant_fraction
            if profile is not None
            else PAPER_MAX_PROPELLANT_FRACTION
        )
        constraints = replace(constraints, max_propellant_fraction=float(lam))
    return GuidanceProblem(
        gravity_m_s2=gravity_m_s2,
        vehicle=vehicle,
        initial_pos_m=initial_pos_m,
        initial_vel_m_s=initial_vel_m_s,
        target_pos_m=target_pos_m,
        target_vel_m_s=target_vel_m_s,
        constraints=constraints,
        discretisation=discretisation,
        time_of_flight_s=time_of_flight_s,
        name=name,
        terminal_descent=terminal_descent,
    )
