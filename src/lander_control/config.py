"""Parameters of the controller; their defaults are ``config/nodes/control.yaml``.

:class:`ControllerConfig` holds every number the controller uses besides the vehicle profile: the PD
gains, how the reference point is found, how the thrusts are allocated, and the node's rate and
stale-state timeout. A field left out is the parameter file's value, so that file is the one home
of every default. Build it with :meth:`ControllerConfig.from_mapping` (or
:func:`load_control_config` for another parameter file); a bad value raises
:class:`~lander_core.validate.ConfigError` naming the parameter, e.g.
``control.kp_position: must be > 0, got -1``.
"""

from __future__ import annotations

import enum
import os
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

from lander_core import files
from lander_core.validate import ConfigError, integer, number, reject_unknown, text


class ReferenceMode(enum.Enum):
    """How ``r_ref(t_ref)`` is picked from the guidance path."""

    KDTREE = "kdtree"  # paper section 4.2: nearest planned position, monotone in t_ref
    TIME = "time"  # the path sampled at the current episode time


class AttitudeReferenceMode(enum.Enum):
    """The attitude the attitude PD tracks."""

    UPRIGHT = "upright"  # the paper's implementation: identity, not rotating
    THRUST = "thrust"  # body +Z along the commanded force (attitude_reference module)


class AllocationMethod(enum.Enum):
    """How Problem 3 (thrust allocation) is posed."""

    SLSQP = "slsqp"  # the paper's: wrench residual only, equality constraints (3), (4)
    SLSQP_FUEL = "slsqp_fuel"  # same constraints, plus a weight on the summed thrust
    MIQP = "miqp"  # fuel + eq. 31 residual over the plant's on/off set, exact (miqp_allocation)


class FailurePolicy(enum.Enum):
    """What a tick does when the allocation solver reports failure."""

    PREVIOUS = "previous"  # repeat the previous command
    BOUNDED_LSQ = "bounded_lsq"  # drop (3), (4) as hard constraints: bounded least squares


class EngineCutoff(enum.Enum):
    """What the controller does once the vehicle is on the ground."""

    NONE = "none"  # keep flying the final point of the path (thrust near the weight)
    ALL_FEET = "all_feet"  # all thrusters off for the rest of the episode once four feet touch


#: Rates the node is specified for; other positive rates are accepted but not benchmarked.
SUPPORTED_RATES_HZ = (60.0, 120.0)

#: The node parameter file holding the defaults of :class:`ControllerConfig`.
PARAMETER_FILE = "control"


def _shipped_value(key: str) -> Any:
    params = files.node_parameters(PARAMETER_FILE)
    if key not in params:
        raise ConfigError(f"{PARAMETER_FILE}.yaml: parameter {key} missing")
    return params[key]


def _shipped(key: str) -> Any:
    """A dataclass field whose default is the value of ``config/nodes/control.yaml``."""
    return field(default_factory=lambda: _shipped_value(key))


@dataclass(frozen=True)
class ControllerConfig:
    """Controller parameters (names as in the ROS parameter file, which holds the defaults).

    Validated at construction; enum fields accept their string values.
    """

    kp_position: float = _shipped("kp_position")  # K_p,r, 1/s^2
    kd_position: float = _shipped("kd_position")  # K_d,r, 1/s
    kp_attitude: float = _shipped("kp_attitude")  # K_p,q, 1/s^2
    kd_attitude: float = _shipped("kd_attitude")  # K_d,q, 1/s
    reference_mode: ReferenceMode = _shipped("reference_mode")
    #: kdtree: project onto the path segments, not just the nodes
    reference_interpolate: bool = _shipped("reference_interpolate")
    attitude_reference: AttitudeReferenceMode = _shipped("attitude_reference")
    #: thrust: limits and bandwidth of the attitude reference model
    attitude_max_tilt_deg: float = _shipped("attitude_max_tilt_deg")
    attitude_max_rate_deg_s: float = _shipped("attitude_max_rate_deg_s")
    attitude_max_accel_deg_s2: float = _shipped("attitude_max_accel_deg_s2")
    attitude_bandwidth_rad_s: float = _shipped("attitude_bandwidth_rad_s")
    allocation_method: AllocationMethod = _shipped("allocation_method")
    fuel_weight: float = _shipped("fuel_weight")  # slsqp_fuel: weight of sum(T) / rho_2
    balance_weight: float = _shipped("balance_weight")  # slsqp_fuel: weight of |T|^2 / rho_2^2
    #: miqp: weight c of sum(T) / rho_2 against |Q|^2 / 2 rho_2^2
    miqp_fuel_weight: float = _shipped("miqp_fuel_weight")
    #: miqp: eps of the tie-break (definite Hessian, balance)
    miqp_regularisation: float = _shipped("miqp_regularisation")
    max_iterations: int = _shipped("max_iterations")  # SLSQP iteration limit per tick
    tolerance: float = _shipped("tolerance")  # SLSQP ftol on the scaled objective
    on_failure: FailurePolicy = _shipped("on_failure")
    #: bounded_lsq: torque residual weight (1: eq. 31's norm)
    fallback_torque_weight: float = _shipped("fallback_torque_weight")
    engine_cutoff: EngineCutoff = _shipped("engine_cutoff")
    rate_hz: float = _shipped("rate_hz")  # control loop rate (node timer)
    #: node: all thrusters off when the state is older than this
    stale_state_timeout_s: float = _shipped("stale_state_timeout_s")
    #: predict the state forward by the expected command age (lander_control.delay)
    delay_compensation: bool = _shipped("delay_compensation")
    delay_window_ticks: int = _shipped("delay_window_ticks")  # ages the expectation is over
    #: in-flight re-planning (lander_control.replanning): rate (0: off), error trigger (0: off)
    replan_hz: float = _shipped("replan_hz")
    replan_error_m: float = _shipped("replan_error_m")
    replan_min_interval_s: float = _shipped("replan_min_interval_s")  # between two requests
    replan_deadline_s: float = _shipped("replan_deadline_s")  # a later answer is not used
    replan_blend_s: float = _shipped("replan_blend_s")  # a new path is blended in over this
    #: no re-plan with less than this left before the terminal descent's gate (or the landing)
    replan_gate_margin_s: float = _shipped("replan_gate_margin_s")

    def __post_init__(self) -> None:
        values = _validated({k: getattr(self, k) for k in self.keys()}, "control")
        for key, value in values.items():
            object.__setattr__(self, key, value)

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], *, where: str = "control") -> ControllerConfig:
        """Validate a mapping of parameter names to values; missing names take the file's."""
        if not isinstance(data, Mapping):
            raise ConfigError(f"{where}: expected a mapping of parameters, got {data!r}")
        reject_unknown(data, set(cls.keys()), where)
        full = {k: data[k] if k in data else _shipped_value(k) for k in cls.keys()}
        return cls(**_validated(full, where))

    @classmethod
    def keys(cls) -> tuple[str, ...]:
        """The parameter names, in declaration order."""
        return tuple(f.name for f in fields(cls))

    def to_mapping(self) -> dict[str, Any]:
        """Plain values (enums as their strings), as in the parameter file."""
        return {k: (v.value if isinstance(v, enum.Enum) else v) for k, v in asdict(self).items()}

    @property
    def period_s(self) -> float:
        return 1.0 / self.rate_hz


def _validated(data: Mapping[str, Any], where: str) -> dict[str, Any]:
    """Every parameter of ``data`` (all present) checked, numbers as floats, choices as enums."""
    out: dict[str, Any] = {
        key: number(data, key, where, min_value=0.0, strict_min=True)
        for key in ("kp_position", "kd_position", "kp_attitude", "kd_attitude")
    }
    if not isinstance(data["reference_interpolate"], bool):
        raise ConfigError(
            f"{where}.reference_interpolate: must be true or false, "
            f"got {data['reference_interpolate']!r}"
        )
    out["reference_interpolate"] = data["reference_interpolate"]
    if not isinstance(data["delay_compensation"], bool):
        raise ConfigError(
            f"{where}.delay_compensation: must be true or false, got {data['delay_compensation']!r}"
        )
    out["delay_compensation"] = data["delay_compensation"]
    out["delay_window_ticks"] = integer(data, "delay_window_ticks", where, min_value=1)
    for key in ("replan_hz", "replan_error_m", "replan_blend_s", "replan_gate_margin_s"):
        out[key] = number(data, key, where, min_value=0.0, max_value=1000.0)
    for key in ("replan_min_interval_s", "replan_deadline_s"):
        out[key] = number(data, key, where, min_value=0.0, strict_min=True, max_value=1000.0)
    rate_hz = number(data, "rate_hz", where, min_value=0.0, strict_min=True, max_value=1000.0)
    timeout_s = number(data, "stale_state_timeout_s", where, min_value=0.0, strict_min=True)
    if timeout_s < 1.0 / rate_hz:
        raise ConfigError(
            f"{where}.stale_state_timeout_s: must be at least one control period "
            f"(1 / rate_hz = {1.0 / rate_hz:g} s), got {timeout_s:g}"
        )
    out.update(
        reference_mode=_choice(data, "reference_mode", where, ReferenceMode),
        attitude_reference=_choice(data, "attitude_reference", where, AttitudeReferenceMode),
        attitude_max_tilt_deg=number(
            data, "attitude_max_tilt_deg", where, min_value=0.0, strict_min=True, max_value=80.0
        ),
        attitude_max_rate_deg_s=number(
            data, "attitude_max_rate_deg_s", where, min_value=0.0, strict_min=True
        ),
        attitude_max_accel_deg_s2=number(
            data, "attitude_max_accel_deg_s2", where, min_value=0.0, strict_min=True
        ),
        attitude_bandwidth_rad_s=number(
            data, "attitude_bandwidth_rad_s", where, min_value=0.0, strict_min=True
        ),
        allocation_method=_choice(data, "allocation_method", where, AllocationMethod),
        fuel_weight=number(
            data, "fuel_weight", where, min_value=0.0, strict_min=True, max_value=1.0
        ),
        balance_weight=number(data, "balance_weight", where, min_value=0.0, max_value=1.0),
        miqp_fuel_weight=number(data, "miqp_fuel_weight", where, min_value=0.0, max_value=1.0),
        miqp_regularisation=number(
            data, "miqp_regularisation", where, min_value=1e-12, max_value=1e-3
        ),
        max_iterations=integer(data, "max_iterations", where, min_value=1),
        tolerance=number(data, "tolerance", where, min_value=0.0, strict_min=True, max_value=1e-3),
        on_failure=_choice(data, "on_failure", where, FailurePolicy),
        fallback_torque_weight=number(
            data, "fallback_torque_weight", where, min_value=0.0, strict_min=True, max_value=1e3
        ),
        engine_cutoff=_choice(data, "engine_cutoff", where, EngineCutoff),
        rate_hz=rate_hz,
        stale_state_timeout_s=timeout_s,
    )
    return out


def load_control_config(name_or_path: str | os.PathLike[str] = "control") -> ControllerConfig:
    """Read a node parameter file (``/**: ros__parameters:`` layout) by shipped name or path."""
    path = files.resolve(name_or_path, "nodes")
    return config_from_parameter_file(files.load_yaml(path), where=Path(path).name)


def config_from_parameter_file(data: Mapping[str, Any], *, where: str) -> ControllerConfig:
    """The controller parameters of a parsed ROS parameter file, from any node-name section."""
    for node_name, section in data.items():
        if isinstance(section, Mapping) and "ros__parameters" in section:
            params = section["ros__parameters"]
            return ControllerConfig.from_mapping(params, where=f"{where}: {node_name}")
    raise ConfigError(f"{where}: no 'ros__parameters' section")


def _choice(data: Mapping[str, Any], key: str, where: str, kind: type[enum.Enum]) -> Any:
    value = data[key]
    if isinstance(value, kind):
        return value
    raw = text(data, key, where)
    try:
        return kind(raw)
    except ValueError:
        allowed = ", ".join(m.value for m in kind)
        raise ConfigError(f"{where}.{key}: must be one of {allowed}, got {raw!r}") from None
