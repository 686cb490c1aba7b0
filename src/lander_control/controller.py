"""The paper's controller (Figure 4): reference, PD + feedforward, IK estimator, allocation.

One :meth:`LanderController.compute` call is one controller tick::

    ref    = r_ref(t_ref)                        reference.PathReference
    a_des  = r_ddot_ref + K_p e_r + K_d e_v      pd.position_acceleration
    q_ref  = upright, or body +Z along m (a_des - g)   attitude_reference (attitude_reference)
    q_ddot = PD + feedforward on the attitude error    pd.attitude_q_ddot
    w      = (F~_b, M~_b)                        ik.IkEstimator (eqs. 5, 29, 7, 8, 6)
    T      = Problem 3                           allocation.ThrustAllocator
    |Q|    = eq. 31 of the plant-clipped T       profile.thrusters.clip

The command carries the requested (unclipped) thrusts; the plant applies its own clip rule. A
failed allocation is never used: the tick repeats the previous command (or, if configured, the
bounded least-squares thrusts) and the failure is counted in :attr:`LanderController.stats`.
While the wrench stays out of reach, ticks after a failure check reach by bounded least squares
first and skip the SLSQP run that would fail (counted as ``unreachable``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from lander_control import pd
from lander_control.allocation import AllocationResult, ThrustAllocator, allocation_matrix
from lander_control.attitude_reference import (
    AttitudeLimits,
    AttitudeTarget,
    ThrustAttitudeReference,
)
from lander_control.config import (
    AllocationMethod,
    AttitudeReferenceMode,
    ControllerConfig,
    EngineCutoff,
    FailurePolicy,
)
from lander_control.ik import IkEstimator, Wrench
from lander_control.miqp_allocation import MiqpAllocator
from lander_control.reference import BlendedReference, PathReference, ReferencePoint
from lander_core import rotations
from lander_core.profile import VehicleProfile
from lander_core.types import GuidancePath, ThrustCommand, VehicleState

#: The attitude reference of the paper's implementation: upright, not rotating.
ATTITUDE_REFERENCE = rotations.IDENTITY
#: Relative to rho_2: a closest-reachable-wrench residual above this means (3), (4) cannot hold.
REACH_TOLERANCE = 1e-6
_ZERO3 = np.zeros(3)
_ZERO3.setflags(write=False)


def all_off_command(*, t_s: float = 0.0, state_tick: int = 0, tick: int = 0) -> ThrustCommand:
    """Every thruster off: for no path, a stale state, or the end of an episode."""
    return ThrustCommand(
        upper_n=np.zeros(4),
        lower_n=np.zeros(4),
        tick=tick,
        state_tick=state_tick,
        residual_q_n=0.0,
        t_ref_s=0.0,
        t_s=float(t_s),
    )


@dataclass
class ControllerStats:
    """Counters since construction or the last :meth:`LanderController.reset`."""

    ticks: int = 0  # compute() calls
    solves: int = 0  # SLSQP solves attempted
    failed_solves: int = 0  # SLSQP reported failure (or left the bounds)
    fallback_previous: int = 0  # ticks that repeated the previous command
    fallback_lsq: int = 0  # ticks that used the bounded least-squares thrusts
    unreachable: int = 0  # of those, ticks where SLSQP was skipped: wrench shown out of reach
    invalid_states: int = 0  # states with non-finite values: all off
    no_path: int = 0  # ticks without a path: all off
    holding_ticks: int = 0  # ticks past the end of the path (final point held)
    cutoff_ticks: int = 0  # ticks all off after the engine cut-off on touchdown
    iterations_total: int = 0
    iterations_max: int = 0
    last_status: int = 0
    last_message: str = ""
    failure_messages: dict[str, int] = field(default_factory=dict)

    def as_dict(self) -> dict[str, object]:
        return {k: (dict(v) if isinstance(v, dict) else v) for k, v in self.__dict__.items()}


@dataclass(frozen=True)
class TickDetail:
    """Intermediate values of the last tick, for logging and tests."""

    reference: ReferencePoint
    accel_des_world_m_s2: np.ndarray
    q_ddot_des: np.ndarray
    wrench: Wrench
    allocation: AllocationResult | None  # the SLSQP attempt (None: skipped, out of reach)
    thrust_n: np.ndarray  # the command's requested thrusts
    clipped_n: np.ndarray  # after the plant clip rule
    used_fallback: bool
    attitude: AttitudeTarget | None = None  # the attitude reference (None: upright)


class LanderController:
    """PD + feedforward + IK estimator + SLSQP allocation, for one vehicle profile."""

    def __init__(
        self,
        profile: VehicleProfile,
        config: ControllerConfig | None = None,
        path: GuidancePath | None = None,
    ):
        self.profile = profile
        self.config = config if config is not None else ControllerConfig()
        self.estimator = IkEstimator(profile)
        th = profile.thrusters
        self.clip = th.clip
        self.matrix = allocation_matrix(
            th.positions_body_m, th.directions_body, self.estimator.com_body_m
        )
        if self.config.allocation_method is AllocationMethod.MIQP:
            # the residual is a cost there, not a constraint: no wrench is out of its reach
            self.allocator: ThrustAllocator = MiqpAllocator(
                self.matrix, th.clip, profile.body.torque_norm_m, self.config
            )
            self._checks_reach = False
        else:
            self.allocator = ThrustAllocator(
                self.matrix, th.clip.max_n, profile.body.torque_norm_m, self.config
            )
            self._checks_reach = True
        self.stats = ControllerStats()
        self.last_detail: TickDetail | None = None
        self._attitude = attitude_reference_for(self.config)
        self._last_t_s: float | None = None
        self._reference: PathReference | BlendedReference | None = None
        self.path_id = 0  # the id of the path in force (0: none, or not numbered)
        self._previous_n: np.ndarray | None = None
        self._in_fallback = False
        # a bounded least-squares residual above this means the wrench is out of reach
        self._reach_tolerance_n = REACH_TOLERANCE * th.clip.max_n
        self.reset(path)

    @property
    def has_path(self) -> bool:
        return self._reference is not None

    @property
    def reference(self) -> PathReference | BlendedReference | None:
        return self._reference

    @property
    def path_end_s(self) -> float:
        """Episode time at which the path in force ends (NaN: no path)."""
        return math.nan if self._reference is None else self._reference.end_s

    def reset(self, path: GuidancePath | None, *, path_id: int = 0) -> None:
        """Start a new episode on ``path`` (None: every tick is all off)."""
        c = self.config
        self._reference = (
            None
            if path is None
            else PathReference(path, c.reference_mode, interpolate=c.reference_interpolate)
        )
        self.path_id = int(path_id) if path is not None else 0
        self._previous_n = None
        self._in_fallback = False
        self._cut_off = False
        self._last_t_s = None
        if self._attitude is not None:
            self._attitude.reset()
        if isinstance(self.allocator, MiqpAllocator):
            self.allocator.reset()
        self.stats = ControllerStats()
        self.last_detail = None

    def switch_path(
        self, path: GuidancePath, *, start_s: float, t_now_s: float, blend_s: float,
        path_id: int = 0,
    ) -> None:  # fmt: skip
        """A re-plan takes over in flight: ``path`` starts at episode time ``start_s`` and is
        blended in from ``t_now_s`` over ``blend_s`` (:class:`BlendedReference`). Everything
        else (attitude reference, allocation warm start, counters) carries on."""
        c = self.config
        new = PathReference(
            path, c.reference_mode, interpolate=c.reference_interpolate, start_s=start_s
        )
        old = self._reference
        if isinstance(old, BlendedReference):
            old = old.new if old.done(t_now_s) else old
        self._reference = new if old is None else BlendedReference(old, new, t_now_s, blend_s)
        self.path_id = int(path_id)

    def compute(self, state: VehicleState, t_s: float) -> ThrustCommand:
        """One tick: the requested thrusts for ``state`` at episode time ``t_s``."""
        st = self.stats
        st.ticks += 1
        if self._reference is None:
            st.no_path += 1
            return all_off_command(t_s=t_s, state_tick=state.tick)
        if not _finite_state(state):
            st.invalid_states += 1
            return all_off_command(t_s=t_s, state_tick=state.tick)
        c = self.config
        if c.engine_cutoff is EngineCutoff.ALL_FEET and all(state.foot_contacts):
            self._cut_off = True  # engine shutdown on touchdown is final for the episode
        if self._cut_off:
            st.cutoff_ticks += 1
            return all_off_command(t_s=t_s, state_tick=state.tick)
        q = rotations.normalize(state.q_world_body)
        omega = np.asarray(state.omega_world_rad_s, dtype=float)
        mass = float(state.mass_kg)

        if isinstance(self._reference, BlendedReference) and self._reference.done(t_s):
            self._reference = self._reference.new
        ref = self._reference.lookup(state.pos_world_m, t_s)
        if ref.holding:
            st.holding_ticks += 1
        accel_des = pd.position_acceleration(
            ref.pos_world_m,
            ref.vel_world_m_s,
            ref.accel_world_m_s2,
            state.pos_world_m,
            state.vel_world_m_s,
            c.kp_position,
            c.kd_position,
        )
        attitude = self._attitude_target(q, mass, accel_des, ref.jerk_world_m_s3, t_s)
        if attitude is None:
            q_ddot = pd.attitude_q_ddot(
                q, omega, ATTITUDE_REFERENCE, _ZERO3, _ZERO3, c.kp_attitude, c.kd_attitude
            )
        else:
            q_ddot = pd.attitude_q_ddot(
                q, omega, attitude.q_world_body, attitude.omega_world_rad_s,
                attitude.ang_accel_world_rad_s2, c.kp_attitude, c.kd_attitude,
            )  # fmt: skip
        wrench = self.estimator.wrench(q, omega, mass, accel_des, q_ddot)
        target = wrench.vector

        result, thrust, used_fallback = self.allocate(target)
        clipped = self.clip.apply(thrust)
        residual = self.allocator.residual_n(clipped, target)
        self.last_detail = TickDetail(
            reference=ref,
            accel_des_world_m_s2=accel_des,
            q_ddot_des=q_ddot,
            wrench=wrench,
            allocation=result,
            thrust_n=thrust,
            clipped_n=clipped,
            used_fallback=used_fallback,
            attitude=attitude,
        )
        return ThrustCommand(
            upper_n=thrust[:4].copy(),
            lower_n=thrust[4:].copy(),
            state_tick=state.tick,
            residual_q_n=residual,
            t_ref_s=ref.t_ref_s,
            t_s=float(t_s),
            attitude_ref=(ATTITUDE_REFERENCE if attitude is None else attitude.q_world_body).copy(),
        )

    def _attitude_target(
        self,
        q: np.ndarray,
        mass_kg: float,
        accel_des: np.ndarray,
        jerk_ref: np.ndarray,
        t_s: float,
    ) -> AttitudeTarget | None:
        """The attitude reference of this tick (None: upright): body +Z along the commanded
        force ``m (a_des - g)``, advanced by the episode time since the previous tick; the
        plan's jerk gives the force's rate of change."""
        if self._attitude is None:
            return None
        dt_s = 0.0 if self._last_t_s is None else float(t_s) - self._last_t_s
        self._last_t_s = float(t_s)
        force = mass_kg * (accel_des - self.estimator.gravity_m_s2)
        return self._attitude.update(force, dt_s, q, mass_kg * jerk_ref)

    def allocate(self, target: np.ndarray) -> tuple[AllocationResult | None, np.ndarray, bool]:
        """Problem 3 for the (6,) body wrench ``target``, with the failure policy, as one tick.

        Returns (the SLSQP result, or None when skipped as out of reach; the thrusts to command;
        whether they came from a fallback). Updates the warm start and :attr:`stats`.
        """
        result, thrust, used_fallback = self._allocate(target)
        self._previous_n = thrust
        self._in_fallback = used_fallback
        return result, thrust, used_fallback

    def _allocate(self, target: np.ndarray) -> tuple[AllocationResult | None, np.ndarray, bool]:
        st = self.stats
        lsq_policy = self.config.on_failure is FailurePolicy.BOUNDED_LSQ
        if self._in_fallback and lsq_policy and self._checks_reach:
            # out-of-reach wrenches come in runs (e.g. a path that starts with a thrust direction
            # the vehicle cannot produce upright): while in one, check reach first by BVLS, which
            # costs a fifth of an SLSQP run that is bound to fail
            lsq = self.allocator.solve_bounded_lsq(target)
            if lsq.success and lsq.residual_n > self._reach_tolerance_n:
                st.unreachable += 1
                st.fallback_lsq += 1
                return None, lsq.thrust_n, True
        result = self.allocator.solve(target, self._previous_n)
        st.solves += 1
        st.iterations_total += result.iterations
        st.iterations_max = max(st.iterations_max, result.iterations)
        st.last_status = result.status
        st.last_message = result.message
        if result.success:
            return result, result.thrust_n, False
        st.failed_solves += 1
        st.failure_messages[result.message] = st.failure_messages.get(result.message, 0) + 1
        if lsq_policy:
            lsq = self.allocator.solve_bounded_lsq(target)
            if lsq.success:
                st.fallback_lsq += 1
                return result, lsq.thrust_n, True
        st.fallback_previous += 1
        if self._previous_n is None:  # nothing to repeat on the first tick: all off
            return result, np.zeros(8), True
        return result, self._previous_n.copy(), True


def attitude_reference_for(config: ControllerConfig) -> ThrustAttitudeReference | None:
    """The thrust-following attitude reference of a configuration (None: upright)."""
    if config.attitude_reference is not AttitudeReferenceMode.THRUST:
        return None
    return ThrustAttitudeReference(
        AttitudeLimits(
            max_tilt_rad=math.radians(config.attitude_max_tilt_deg),
            max_rate_rad_s=math.radians(config.attitude_max_rate_deg_s),
            max_accel_rad_s2=math.radians(config.attitude_max_accel_deg_s2),
            bandwidth_rad_s=config.attitude_bandwidth_rad_s,
        )
    )


def _finite_state(state: VehicleState) -> bool:
    arrays = (state.pos_world_m, state.vel_world_m_s, state.q_world_body, state.omega_world_rad_s)
    if not all(np.all(np.isfinite(a)) for a in arrays):
        return False
    mass = float(state.mass_kg)
    return np.isfinite(mass) and mass > 0.0 and float(np.linalg.norm(state.q_world_body)) > 0.5
