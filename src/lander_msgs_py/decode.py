"""Messages to :mod:`lander_core.types` dataclasses: the decoding half of the conversions.

The functions read fields by their names in the ``lander_msgs`` definitions and nothing else, so
they take the generated rclpy message classes and the messages ``mcap-ros2-support`` decodes from
a recording's embedded schemas alike. Importing this module needs neither rclpy nor the interface
package; :mod:`lander_msgs_py.convert` (the encoding half) re-exports every function here.

Large arrays travel as flat ``float64[]`` fields; (N, 3) arrays are stored row by row.
"""

from __future__ import annotations

import array

import numpy as np

from lander_core import types


def time_s(stamp) -> float:
    """Seconds of a ``builtin_interfaces/Time``."""
    return stamp.sec + stamp.nanosec * 1e-9


def vec(msg) -> np.ndarray:
    """(3,) array of a ``Point`` or ``Vector3``."""
    return np.array([msg.x, msg.y, msg.z], dtype=float)


def quat(msg) -> np.ndarray:
    """(4,) array (x, y, z, w) of a ``Quaternion``."""
    return np.array([msg.x, msg.y, msg.z, msg.w], dtype=float)


def unflat(values, columns: int | None = None) -> np.ndarray:
    """A flat ``float64[]`` field as an array, (N, columns) when ``columns`` is given.

    Raises ValueError when the length is not a multiple of ``columns``.
    """
    arr = (
        np.frombuffer(values, dtype=np.float64)
        if isinstance(values, array.array)
        else (np.asarray(values, dtype=np.float64))
    )
    arr = arr.copy()
    if columns is not None:
        if arr.size % columns:
            raise ValueError(f"flat array of {arr.size} values is not a multiple of {columns}")
        arr = arr.reshape(-1, columns)
    return arr


def msg_to_state(msg) -> types.VehicleState:
    """The state of a ``LanderState``; raises ValueError for an unknown phase."""
    return types.VehicleState(
        t_s=float(msg.t_s),
        tick=int(msg.tick),
        pos_world_m=vec(msg.position),
        vel_world_m_s=vec(msg.velocity),
        q_world_body=quat(msg.orientation),
        omega_world_rad_s=vec(msg.angular_velocity),
        mass_kg=float(msg.mass_kg),
        com_body_m=vec(msg.com_body),
        foot_contacts=tuple(bool(c) for c in msg.foot_contact),
        phase=types.FlightPhase(msg.phase),
    )


def msg_to_command(msg) -> types.ThrustCommand:
    """The command of a ``ThrustCommand``; ``t_s`` is its header stamp."""
    return types.ThrustCommand(
        upper_n=np.array(msg.upper_n, dtype=float),
        lower_n=np.array(msg.lower_n, dtype=float),
        tick=int(msg.tick),
        state_tick=int(msg.state_tick),
        residual_q_n=float(msg.residual_q_n),
        t_ref_s=float(msg.t_ref_s),
        t_s=time_s(msg.header.stamp),
        attitude_ref=attitude_reference(getattr(msg, "attitude_ref", None)),
    )


def attitude_reference(q) -> np.ndarray:
    """A command's recorded attitude reference; upright when the recording has none (made before
    commands carried it) or holds zeros."""
    q = np.zeros(4) if q is None else np.asarray(q, dtype=float).reshape(4)
    return q / np.linalg.norm(q) if np.linalg.norm(q) > 0.0 else np.array([0.0, 0.0, 0.0, 1.0])


def msg_to_path(msg) -> types.GuidancePath:
    """The path of a ``GuidancePath``; raises ValueError when its arrays disagree in length or it
    has fewer than two nodes."""
    t = unflat(msg.t_s)
    arrays = {
        "position_m": unflat(msg.position_m, 3),
        "velocity_m_s": unflat(msg.velocity_m_s, 3),
        "accel_thrust_m_s2": unflat(msg.accel_thrust_m_s2, 3),
        "mass_kg": unflat(msg.mass_kg),
        "sigma_m_s2": unflat(msg.sigma_m_s2),
    }
    for name, values in arrays.items():
        if values.shape[0] != t.shape[0]:
            raise ValueError(
                f"GuidancePath.{name} has {values.shape[0]} nodes, t_s has {t.shape[0]}"
            )
    if t.shape[0] < 2:
        raise ValueError(f"GuidancePath has {t.shape[0]} nodes; a path needs at least 2")
    return types.GuidancePath(
        t_s=t,
        pos_world_m=arrays["position_m"],
        vel_world_m_s=arrays["velocity_m_s"],
        accel_thrust_m_s2=arrays["accel_thrust_m_s2"],
        mass_kg=arrays["mass_kg"],
        sigma_m_s2=arrays["sigma_m_s2"],
        status=types.GuidanceStatus(msg.status),
        fuel_kg=float(msg.fuel_kg),
        message=str(msg.message),
        gravity_m_s2=vec(msg.gravity),
    )
