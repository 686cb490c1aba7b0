"""Conversions between ``lander_msgs`` messages and :mod:`lander_core.types` dataclasses, and
between ``PlanPath`` requests and :class:`~lander_core.problem.GuidanceProblem`.

Large arrays travel as flat ``float64[]`` fields; (N, 3) arrays are stored row by row. The
decoding half (message to dataclass) lives in :mod:`lander_msgs_py.decode`, which needs no
generated classes, so that recordings are read with the very same functions; it is re-exported
here.
"""

from __future__ import annotations

import array
import math
from collections.abc import Callable

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped
from lander_msgs.msg import (
    AppliedThrust,
    EpisodeStatus,
    GuidancePath,
    LanderState,
    ThrustCommand,
)
from lander_msgs.srv import PlanPath

from lander_core import types
from lander_core.problem import (
    Discretisation,
    GuidanceProblem,
    PathConstraints,
    TerminalDescent,
    Vehicle,
    build_problem,
)
from lander_core.profile import VehicleProfile, load_profile
from lander_core.validate import ConfigError
from lander_msgs_py.decode import msg_to_command as msg_to_command
from lander_msgs_py.decode import msg_to_path as msg_to_path
from lander_msgs_py.decode import msg_to_state as msg_to_state
from lander_msgs_py.decode import time_s as time_s
from lander_msgs_py.decode import vec

WORLD_FRAME = "world"
BODY_FRAME = "body"


def time_msg(t_s: float) -> Time:
    """A ``builtin_interfaces/Time`` from seconds (non-negative)."""
    ns = int(round(max(t_s, 0.0) * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _flat(values: np.ndarray) -> array.array:
    out = array.array("d")
    out.frombytes(np.ascontiguousarray(values, dtype=np.float64).tobytes())
    return out


def _set_vec(msg, values: np.ndarray) -> None:
    msg.x, msg.y, msg.z = (float(v) for v in values)


# --- state -------------------------------------------------------------------------------------


def state_to_msg(
    state: types.VehicleState, *, episode: int = 0, propellant_kg: float = math.nan
) -> LanderState:
    msg = LanderState()
    msg.header.stamp = time_msg(state.t_s)
    msg.header.frame_id = WORLD_FRAME
    msg.episode = int(episode)
    msg.tick = int(state.tick)
    msg.t_s = float(state.t_s)
    _set_vec(msg.position, state.pos_world_m)
    _set_vec(msg.velocity, state.vel_world_m_s)
    q = state.q_world_body
    msg.orientation.x, msg.orientation.y = float(q[0]), float(q[1])
    msg.orientation.z, msg.orientation.w = float(q[2]), float(q[3])
    _set_vec(msg.angular_velocity, state.omega_world_rad_s)
    msg.mass_kg = float(state.mass_kg)
    msg.propellant_kg = float(propellant_kg)
    _set_vec(msg.com_body, state.com_body_m)
    msg.foot_contact = [bool(c) for c in state.foot_contacts]
    msg.phase = int(state.phase)
    return msg


# --- thrust ------------------------------------------------------------------------------------


def command_to_msg(
    cmd: types.ThrustCommand,
    *,
    episode: int = 0,
    stamp_s: float | None = None,
    thrust_off: bool = False,
) -> ThrustCommand:
    msg = ThrustCommand()
    msg.header.stamp = time_msg(cmd.t_s if stamp_s is None else stamp_s)
    msg.header.frame_id = BODY_FRAME
    msg.episode = int(episode)
    msg.tick = int(cmd.tick)
    msg.state_tick = int(cmd.state_tick)
    msg.upper_n = np.asarray(cmd.upper_n, dtype=float)
    msg.lower_n = np.asarray(cmd.lower_n, dtype=float)
    msg.residual_q_n = float(cmd.residual_q_n)
    msg.t_ref_s = float(cmd.t_ref_s)
    msg.attitude_ref = np.asarray(cmd.attitude_ref, dtype=float)
    msg.thrust_off = bool(thrust_off)
    return msg


def applied_to_msg(
    upper_n: np.ndarray,
    lower_n: np.ndarray,
    *,
    t_s: float,
    tick: int,
    episode: int,
    command_tick: int,
    stale: bool,
    mass_flow_kg_s: float,
) -> AppliedThrust:
    msg = AppliedThrust()
    msg.header.stamp = time_msg(t_s)
    msg.header.frame_id = BODY_FRAME
    msg.episode = int(episode)
    msg.tick = int(tick)
    msg.command_tick = int(command_tick)
    msg.stale = bool(stale)
    msg.upper_n = np.asarray(upper_n, dtype=float)
    msg.lower_n = np.asarray(lower_n, dtype=float)
    msg.mass_flow_kg_s = float(mass_flow_kg_s)
    return msg


def wrench_to_msg(force_body_n, torque_body_n_m, *, stamp: Time) -> WrenchStamped:
    """A desired wrench (body frame, about the controller's centre-of-mass estimate)."""
    msg = WrenchStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = BODY_FRAME
    _set_vec(msg.wrench.force, force_body_n)
    _set_vec(msg.wrench.torque, torque_body_n_m)
    return msg


# --- guidance path -----------------------------------------------------------------------------


def path_to_msg(path: types.GuidancePath, *, stamp_s: float = 0.0) -> GuidancePath:
    msg = GuidancePath()
    msg.header.stamp = time_msg(stamp_s)
    msg.header.frame_id = WORLD_FRAME
    msg.status = int(path.status)
    msg.message = path.message
    msg.t_f_s = float(path.t_f_s)
    msg.fuel_kg = float(path.fuel_kg)
    _set_vec(msg.gravity, path.gravity_m_s2)
    msg.t_s = _flat(path.t_s)
    msg.position_m = _flat(path.pos_world_m)
    msg.velocity_m_s = _flat(path.vel_world_m_s)
    msg.accel_thrust_m_s2 = _flat(path.accel_thrust_m_s2)
    msg.mass_kg = _flat(path.mass_kg)
    msg.sigma_m_s2 = _flat(path.sigma_m_s2)
    return msg


# --- episode status ----------------------------------------------------------------------------


def status_to_msg(
    *,
    episode: int,
    phase: types.FlightPhase,
    outcome: types.Outcome,
    reason: str,
    t_s: float,
    tick: int,
    touchdown_speed_m_s: float,
    miss_distance_m: float,
    miss_horizontal_m: float,
    fuel_used_kg: float,
    stale_commands: int,
    rejected_commands: int,
    oversize_commands: int = 0,
    touchdown_vertical_speed_m_s: float = math.nan,
    touchdown_horizontal_speed_m_s: float = math.nan,
    touchdown_tilt_deg: float = math.nan,
    max_tilt_in_flight_deg: float = math.nan,
) -> EpisodeStatus:
    msg = EpisodeStatus()
    msg.header.stamp = time_msg(t_s)
    msg.header.frame_id = WORLD_FRAME
    msg.episode = int(episode)
    msg.phase = int(phase)
    msg.outcome = int(outcome)
    msg.reason = reason
    msg.t_s = float(t_s)
    msg.tick = int(tick)
    msg.touchdown_speed_m_s = float(touchdown_speed_m_s)
    msg.miss_distance_m = float(miss_distance_m)
    msg.miss_horizontal_m = float(miss_horizontal_m)
    msg.fuel_used_kg = float(fuel_used_kg)
    msg.stale_commands = int(stale_commands)
    msg.rejected_commands = int(rejected_commands)
    msg.oversize_commands = int(oversize_commands)
    msg.touchdown_vertical_speed_m_s = float(touchdown_vertical_speed_m_s)
    msg.touchdown_horizontal_speed_m_s = float(touchdown_horizontal_speed_m_s)
    msg.touchdown_tilt_deg = float(touchdown_tilt_deg)
    msg.max_tilt_in_flight_deg = float(max_tilt_in_flight_deg)
    return msg


def result_status_fields(result) -> dict[str, float]:
    """The touchdown figures of a judge's :class:`~lander_sim.outcome.EpisodeResult` as the
    keyword arguments of :func:`status_to_msg` that carry them."""
    return {
        "touchdown_vertical_speed_m_s": result.touchdown_vertical_speed_m_s,
        "touchdown_horizontal_speed_m_s": result.touchdown_horizontal_speed_m_s,
        "touchdown_tilt_deg": result.touchdown_tilt_deg,
        "max_tilt_in_flight_deg": result.max_tilt_in_flight_deg,
    }


# --- plan request ------------------------------------------------------------------------------

#: Optional limits of :class:`~lander_core.problem.PathConstraints` that ``PlanPath`` carries, all
#: under the same name; off (``None``) travels as 0.
_REQUEST_LIMITS = tuple(k for k in PathConstraints.keys() if k != "max_propellant_fraction")


def problem_to_request(
    problem: GuidanceProblem, *, profile: str = "", run_token: str = ""
) -> PlanPath.Request:
    """The request for ``problem``; ``profile`` names the vehicle profile it was built from and
    ``run_token`` is the run's token (:mod:`lander_msgs_py.rosenv`), when it has one.

    ``None`` (off, or lambda left to the profile, or a searched t_f) travels as 0. The request
    carries a node rate, not a node count: a problem with ``discretisation.n_nodes`` raises
    :class:`~lander_core.validate.ConfigError`.
    """
    if problem.discretisation.n_nodes is not None:
        raise ConfigError(
            "discretisation.n_nodes: a PlanPath request carries nodes_per_second only, "
            f"got n_nodes = {problem.discretisation.n_nodes}"
        )
    req = PlanPath.Request()
    req.profile = profile
    req.run_token = run_token
    v = problem.vehicle
    req.dry_mass_kg, req.wet_mass_kg = float(v.dry_mass_kg), float(v.wet_mass_kg)
    req.thrust_min_n, req.thrust_max_n = float(v.thrust_min_n), float(v.thrust_max_n)
    req.alpha_kg_per_n_s = float(v.alpha_kg_per_n_s)
    _set_vec(req.gravity, problem.gravity_m_s2)
    _set_vec(req.initial_position, problem.initial_pos_m)
    _set_vec(req.initial_velocity, problem.initial_vel_m_s)
    _set_vec(req.target_position, problem.target_pos_m)
    _set_vec(req.target_velocity, problem.target_vel_m_s)
    c = problem.constraints
    req.max_propellant_fraction = _or_zero(c.max_propellant_fraction)
    for key in _REQUEST_LIMITS:
        setattr(req, key, _or_zero(getattr(c, key)))
    req.nodes_per_second = float(problem.discretisation.nodes_per_second)
    req.time_of_flight_s = _or_zero(problem.time_of_flight_s)
    descent = problem.terminal_descent
    if descent is not None:
        req.terminal_gate_height_m = float(descent.gate_height_m)
        req.terminal_descent_speed_m_s = float(descent.speed_m_s)
    return req


def request_to_problem(
    req: PlanPath.Request,
    *,
    profile_loader: Callable[[str], VehicleProfile] = load_profile,
) -> GuidanceProblem:
    """The problem a request describes, its zeros filled by the rule of
    :mod:`lander_core.problem`. Not validated (the planner names bad fields); an unknown
    profile raises :class:`~lander_core.validate.ConfigError`."""
    profile = profile_loader(req.profile) if req.profile else None
    vehicle = (
        None
        if profile is not None
        else Vehicle(
            req.dry_mass_kg,
            req.wet_mass_kg,
            req.thrust_min_n,
            req.thrust_max_n,
            req.alpha_kg_per_n_s,
        )  # fmt: skip
    )
    gravity = vec(req.gravity)
    lam = req.max_propellant_fraction
    constraints = PathConstraints(
        max_propellant_fraction=None if lam == 0.0 else lam,
        **{key: _off_when_not_positive(getattr(req, key)) for key in _REQUEST_LIMITS},
    )
    rate = req.nodes_per_second
    return build_problem(
        vehicle=vehicle,
        profile=profile,
        gravity_m_s2=None if np.all(gravity == 0.0) else gravity,
        initial_pos_m=vec(req.initial_position),
        initial_vel_m_s=vec(req.initial_velocity),
        target_pos_m=vec(req.target_position),
        target_vel_m_s=vec(req.target_velocity),
        constraints=constraints,
        discretisation=Discretisation() if rate == 0.0 else Discretisation(nodes_per_second=rate),
        time_of_flight_s=_off_when_not_positive(req.time_of_flight_s),
        terminal_descent=_terminal_descent(req),
    )


def _terminal_descent(req: PlanPath.Request) -> TerminalDescent | None:
    """None when the gate height is 0 or negative (off); NaN is kept, for the planner to refuse
    by name, and so is a gate with a speed of 0 or less."""
    gate = req.terminal_gate_height_m
    if gate <= 0.0:
        return None
    return TerminalDescent(float(gate), float(req.terminal_descent_speed_m_s))


def _or_zero(value: float | None) -> float:
    return 0.0 if value is None else float(value)


def _off_when_not_positive(value: float) -> float | None:
    """Optional limits travel as 0 (or negative) for "off"; NaN stays, to be refused by name."""
    return None if value <= 0.0 else float(value)
