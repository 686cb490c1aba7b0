"""Settings of the simulator plant and node; their defaults are ``config/nodes/sim.yaml``.

:class:`SimConfig` (the plant's) and :class:`SimNodeConfig` (the node's own) are frozen and
validated at construction; a value left out is the parameter file's, so the file is the one home
of every default. A bad value raises :class:`~lander_core.validate.ConfigError` naming the field,
for example ``sim.physics_hz: must be a whole multiple of publish_hz (60), got 250``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

from lander_core import files
from lander_core.faults import GraphFaults
from lander_core.latency import LatencyModel, parse_latency
from lander_core.validate import ConfigError, integer, number, reject_unknown

#: The node parameter file holding the defaults of both dataclasses.
PARAMETER_FILE = "sim"


def _shipped(key: str) -> Any:
    """A dataclass field whose default is the value of ``config/nodes/sim.yaml``."""

    def value() -> Any:
        params = files.node_parameters(PARAMETER_FILE)
        if key not in params:
            raise ConfigError(f"{PARAMETER_FILE}.yaml: parameter {key} missing")
        return params[key]

    return field(default_factory=value)


@dataclass(frozen=True)
class SimConfig:
    """Fixed-step physics and episode bookkeeping of :class:`~lander_sim.plant.LanderPlant`."""

    physics_hz: int = _shipped("physics_hz")  # fixed physics step rate
    publish_hz: int = _shipped("publish_hz")  # one ``LanderPlant.step()`` is one publish tick
    command_timeout_s: float = _shipped("command_timeout_s")  # thrust drops to zero this long
    # (sim time) after the last command; 0 holds the last command forever
    solver_iterations: int = _shipped("solver_iterations")  # contact solver iterations per step
    contact_friction: float = _shipped("contact_friction")  # feet and body against the ground
    settle_hold_s: float = _shipped("settle_hold_s")  # landed only if at rest this long
    #: tank fill (of m_prop,0) assumed for the ground height; None (a negative value in a
    #: parameter file, which has no null): the planned reserve 1 - lambda of the profile
    rest_propellant_fraction: float | None = _shipped("rest_propellant_fraction")
    aero_enabled: bool = _shipped("aero_enabled")  # per-triangle wind forces (section 5.3)
    render_width_px: int = _shipped("render_width_px")
    render_height_px: int = _shipped("render_height_px")
    camera_distance_m: float = _shipped("camera_distance_m")
    camera_yaw_deg: float = _shipped("camera_yaw_deg")
    camera_pitch_deg: float = _shipped("camera_pitch_deg")

    def __post_init__(self) -> None:
        w = "sim"
        frac = self.rest_propellant_fraction
        if isinstance(frac, (int, float)) and not isinstance(frac, bool) and frac < 0.0:
            object.__setattr__(self, "rest_propellant_fraction", None)
        data = {f.name: getattr(self, f.name) for f in fields(self)}
        for key in ("physics_hz", "publish_hz", "solver_iterations", "render_width_px",
                    "render_height_px"):  # fmt: skip
            integer(data, key, w, min_value=1)
        if self.physics_hz % self.publish_hz != 0:
            raise ConfigError(
                f"{w}.physics_hz: must be a whole multiple of publish_hz "
                f"({self.publish_hz}), got {self.physics_hz}"
            )
        number(data, "command_timeout_s", w, min_value=0.0)
        number(data, "contact_friction", w, min_value=0.0)
        number(data, "settle_hold_s", w, min_value=0.0)
        number(data, "rest_propellant_fraction", w, min_value=0.0, max_value=1.0, allow_none=True)
        number(data, "camera_distance_m", w, min_value=0.0, strict_min=True)
        number(data, "camera_yaw_deg", w)
        number(data, "camera_pitch_deg", w, min_value=-89.0, max_value=89.0)
        if not isinstance(self.aero_enabled, bool):
            raise ConfigError(f"{w}.aero_enabled: must be true or false, got {self.aero_enabled!r}")

    @property
    def substeps(self) -> int:
        """Physics steps per publish tick."""
        return self.physics_hz // self.publish_hz

    @property
    def physics_dt_s(self) -> float:
        return 1.0 / self.physics_hz

    @property
    def publish_dt_s(self) -> float:
        return 1.0 / self.publish_hz

    @classmethod
    def keys(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> SimConfig:
        """Build from a flat mapping of plant parameters; an unknown key is an error."""
        known = set(cls.keys())
        unknown = sorted(set(data) - known)
        if unknown:
            raise ConfigError(
                f"sim: unknown parameter(s) {', '.join(unknown)}; allowed: {sorted(known)}"
            )
        return cls(**data)


@dataclass(frozen=True)
class SimNodeConfig:
    """The sim node's own parameters, and the plant's :class:`SimConfig`."""

    time_factor: float = _shipped("time_factor")  # ``fast`` mode: simulated s per wall s
    gui: bool = _shipped("gui")  # open pybullet's window
    frames_dir: str = _shipped("frames_dir")  # "": no rendered frames
    frames_every: int = _shipped("frames_every")  # render one state of this many
    waiting_republish_s: float = _shipped("waiting_republish_s")  # lockstep: the held state's
    # republish period while waiting for the first command, s (wall)
    fast_barrier: bool = _shipped("fast_barrier")  # fast mode: /clock waits for the controller
    barrier_deadline_s: float = _shipped("barrier_deadline_s")  # wall wait before moving on
    service_deadline_s: float = _shipped("service_deadline_s")  # the same, request outstanding
    latency_model: str = _shipped("latency_model")  # injected command age ("": none)
    latency_seed: int = _shipped("latency_seed")
    faults: str = _shipped("faults")  # injected faults (lander_core.faults; "": none)
    fault_seed: int = _shipped("fault_seed")
    command_loss_s: float = _shipped("command_loss_s")  # no command this long: COMMANDS_LOST
    plant: SimConfig = field(default_factory=SimConfig)

    def __post_init__(self) -> None:
        w = "sim"
        data = {f.name: getattr(self, f.name) for f in fields(self)}
        time_factor = number(data, "time_factor", w, min_value=0.0, strict_min=True)
        if not isinstance(self.gui, bool):
            raise ConfigError(f"{w}.gui: must be true or false, got {self.gui!r}")
        if not isinstance(self.frames_dir, str):
            raise ConfigError(f"{w}.frames_dir: must be a folder or '', got {self.frames_dir!r}")
        integer(data, "frames_every", w, min_value=1)
        number(data, "waiting_republish_s", w, min_value=0.0, strict_min=True)
        if not isinstance(self.fast_barrier, bool):
            raise ConfigError(f"{w}.fast_barrier: must be true or false, got {self.fast_barrier!r}")
        number(data, "barrier_deadline_s", w, min_value=0.0, strict_min=True)
        number(data, "service_deadline_s", w, min_value=0.0, strict_min=True)
        if not isinstance(self.latency_model, str):
            raise ConfigError(f"{w}.latency_model: must be a string, got {self.latency_model!r}")
        parse_latency(self.latency_model, f"{w}.latency_model")
        integer(data, "latency_seed", w, min_value=0)
        if not isinstance(self.faults, str):
            raise ConfigError(f"{w}.faults: must be a string, got {self.faults!r}")
        GraphFaults.parse(self.faults, f"{w}.faults")
        integer(data, "fault_seed", w, min_value=0)
        number(data, "command_loss_s", w, min_value=0.0)
        object.__setattr__(self, "time_factor", float(time_factor))

    @property
    def latency(self) -> LatencyModel | None:
        """The injected command-age model (None: none)."""
        return parse_latency(self.latency_model, "sim.latency_model")

    @property
    def graph_faults(self) -> GraphFaults:
        """The faults this simulator injects."""
        return GraphFaults.parse(self.faults, "sim.faults")

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> SimNodeConfig:
        """Split a node's parameters into its own and the plant's; an unknown key is an error."""
        own = {f.name for f in fields(cls)} - {"plant"}
        reject_unknown(data, own | set(SimConfig.keys()), "sim")
        plant = SimConfig.from_mapping({k: v for k, v in data.items() if k not in own})
        return cls(**{k: v for k, v in data.items() if k in own}, plant=plant)
