"""GNC selections: a named, coherent set of controller parameters and guidance options.

A selection is a YAML file, ``config/gnc/<name>.yaml`` (or any path), read like a profile::

    name: improved
    description: ...
    control:                  # parameters of config/nodes/control.yaml this GNC sets
      reference_mode: time
      ...
    guidance:                 # plan options, set on every scenario flown (they replace its own)
      constraints:            # keys of the scenario's constraints section
        max_thrust_tilt_deg: attitude_limit   # a number, null, or the controller's tilt limit
        thrust_margin: 0.1
      terminal_descent: {gate_height_m: 2.0, speed_m_s: 0.4}   # or null: none
      time_of_flight: searched   # what t_f the plan flies when the run leaves it to the scenario
    profiles:                 # per vehicle profile (the profile's name): more control parameters
      paper: {control: {miqp_fuel_weight: 0.01}}

The controller's parameters are layered, each level over the one before: ``control.yaml``, the
GNC's ``control``, the GNC's ``profiles.<profile>.control``, then what the user sets explicitly
(``-p name=value`` of the offline runner, ``--allocation`` / ``--reference`` of ``run_all.py``,
``--ros-args -p`` of the control node). ``max_thrust_tilt_deg: attitude_limit`` plans thrust
pointing within the attitude limit the controller flies (``attitude_max_tilt_deg``), so that number
has one home. ``guidance.time_of_flight`` (``scenario``, ``searched`` or ``paper``, as the run's
``--tof``) is what the GNC flies when the run leaves the time of flight to the scenario file
(``--tof scenario``, the default); an explicit ``--tof searched`` or ``--tof paper`` wins. The
paper's GNC (``paper.yaml``) sets nothing: the defaults are the paper's.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from lander_control.config import PARAMETER_FILE, ControllerConfig
from lander_core import files
from lander_core.problem import PathConstraints, TerminalDescent
from lander_core.profile import VehicleProfile, load_profile
from lander_core.scenario import Scenario, TimeOfFlight, load_scenario
from lander_core.validate import ConfigError, number, reject_unknown, text

#: The GNC flown when none is named: the paper's.
DEFAULT_GNC = "paper"
#: Folder kind of the GNC files under ``config/``.
GNC_KIND = "gnc"
#: ``max_thrust_tilt_deg`` value meaning "the controller's ``attitude_max_tilt_deg``".
ATTITUDE_LIMIT = "attitude_limit"

_TOP_KEYS = {"name", "description", "control", "guidance", "profiles"}
_GUIDANCE_KEYS = {"constraints", "terminal_descent", "time_of_flight"}
#: Plan options a GNC may set: the scenario's constraints except lambda, which is the vehicle's.
_CONSTRAINT_KEYS = tuple(k for k in PathConstraints.keys() if k != "max_propellant_fraction")


@dataclass(frozen=True)
class GncSelection:
    """One GNC file, validated."""

    name: str
    description: str = ""
    control: Mapping[str, Any] = field(default_factory=dict)
    profile_control: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    #: constraint keys set by the GNC (``max_thrust_tilt_deg`` may be :data:`ATTITUDE_LIMIT`)
    constraints: Mapping[str, Any] = field(default_factory=dict)
    sets_terminal_descent: bool = False  # the file has a ``terminal_descent`` key
    terminal_descent: TerminalDescent | None = None
    #: the time of flight flown when the run leaves it to the scenario (None: the scenario's)
    time_of_flight: TimeOfFlight | None = None
    source: str = ""

    def control_parameters(
        self, profile_name: str, base: Mapping[str, Any] | None = None
    ) -> dict[str, Any]:
        """The controller parameters of ``base`` (default: ``control.yaml``) with this GNC's on
        top, for a profile (by its name), before any explicit override. A whole number given
        for a real parameter becomes a float, so a ROS parameter keeps its declared type."""
        values = dict(files.node_parameters(PARAMETER_FILE) if base is None else base)
        for layer in (self.control, self.profile_control.get(profile_name, {})):
            for key, value in layer.items():
                real = isinstance(values.get(key), float) and not isinstance(value, bool)
                values[key] = float(value) if real and isinstance(value, int) else value
        return values

    def controller_config(
        self,
        profile_name: str,
        overrides: Mapping[str, Any] | None = None,
        base: Mapping[str, Any] | None = None,
    ) -> ControllerConfig:
        """The validated controller parameters: ``base`` (default: ``control.yaml``), this GNC's,
        then ``overrides`` on top."""
        values = self.control_parameters(profile_name, base)
        values.update(overrides or {})
        return ControllerConfig.from_mapping(values, where=f"gnc {self.name!r}: control")

    def guidance_constraints(self, config: ControllerConfig) -> dict[str, Any]:
        """The constraint values this GNC sets, for the controller ``config`` it flies with."""
        return {
            key: (config.attitude_max_tilt_deg if value == ATTITUDE_LIMIT else value)
            for key, value in self.constraints.items()
        }

    def apply(
        self,
        scenario: Scenario,
        config: ControllerConfig,
        *,
        time_of_flight: TimeOfFlight | str = TimeOfFlight.SCENARIO,
    ) -> Scenario:
        """``scenario`` with this GNC's guidance options (replacing its own where both set one),
        for the controller ``config`` it flies with; ``time_of_flight`` is the run's choice (the
        GNC's own applies when the run leaves it to the scenario)."""
        if self.time_of_flight is not None and TimeOfFlight(time_of_flight) is (
            TimeOfFlight.SCENARIO
        ):
            scenario = scenario.with_time_of_flight(self.time_of_flight)
        out = replace(
            scenario,
            constraints=replace(scenario.constraints, **self.guidance_constraints(config)),
        )
        if self.sets_terminal_descent:
            out = replace(out, terminal_descent=self.terminal_descent)
        return out

    def flown(
        self,
        scenario: str | os.PathLike[str] | Scenario,
        overrides: Mapping[str, Any] | None = None,
    ) -> tuple[Scenario, VehicleProfile, ControllerConfig]:
        """What this GNC flies for a scenario (by name, path or value) on the scenario's own
        profile: the scenario with the GNC's guidance options (:meth:`apply`), the profile and
        the controller's parameters (``overrides`` on top)."""
        if not isinstance(scenario, Scenario):
            scenario = load_scenario(scenario)
        profile = load_profile(scenario.profile_name(None))
        config = self.controller_config(profile.name, overrides)
        return self.apply(scenario, config), profile, config


def available_gnc() -> list[str]:
    """The shipped GNC names."""
    return files.available(GNC_KIND)


def load_gnc(name_or_path: str | os.PathLike[str] = DEFAULT_GNC) -> GncSelection:
    """Read and validate a GNC file by shipped name (``paper``, ``improved``) or by path."""
    path = files.resolve(name_or_path, GNC_KIND)
    return gnc_from_dict(files.load_yaml(path), source=str(path))


def gnc_from_dict(data: Mapping[str, Any], *, source: str = "") -> GncSelection:
    """Validate a parsed GNC file; a bad or unknown key raises :class:`ConfigError` naming it."""
    name = data.get("name", Path(source).stem if source else "?")
    w = f"gnc {name!r}"
    reject_unknown(data, _TOP_KEYS, w)
    control = _control_section(data, "control", w)
    profiles = _mapping(data, "profiles", w)
    profile_control = {}
    for profile, section_data in profiles.items():
        wp = f"{w}.profiles.{profile}"
        if not isinstance(section_data, Mapping):
            raise ConfigError(f"{wp}: expected a mapping, got {section_data!r}")
        reject_unknown(section_data, {"control"}, wp)
        profile_control[str(profile)] = _control_section(section_data, "control", wp)
    guidance = _mapping(data, "guidance", w)
    reject_unknown(guidance, _GUIDANCE_KEYS, f"{w}.guidance")
    constraints = _constraints(guidance, f"{w}.guidance")
    descent = None
    if guidance.get("terminal_descent") is not None:
        wt = f"{w}.guidance.terminal_descent"
        section_data = _mapping(guidance, "terminal_descent", f"{w}.guidance")
        reject_unknown(section_data, set(TerminalDescent.keys()), wt)
        descent = TerminalDescent(
            **{k: number(section_data, k, wt) for k in TerminalDescent.keys()}
        )
        if descent.errors():
            raise ConfigError(f"{w}.guidance.{descent.errors()[0]}")
    tof = guidance.get("time_of_flight")
    if tof is not None:
        try:
            tof = TimeOfFlight(tof)
        except ValueError:
            raise ConfigError(
                f"{w}.guidance.time_of_flight: must be one of "
                f"{', '.join(TimeOfFlight.names())}, got {tof!r}"
            ) from None
    selection = GncSelection(
        name=text(data, "name", w, default=name),
        description=text(data, "description", w, default=""),
        control=control,
        profile_control=profile_control,
        constraints=constraints,
        sets_terminal_descent="terminal_descent" in guidance,
        terminal_descent=descent,
        time_of_flight=tof,
        source=source,
    )
    for profile in ("", *profile_control):  # every layer must give a valid controller
        config = selection.controller_config(profile)
        tilt = selection.guidance_constraints(config).get("max_thrust_tilt_deg")
        errors = replace(PathConstraints(), max_thrust_tilt_deg=tilt).errors()
        if errors:
            raise ConfigError(f"{w}.guidance.{errors[0]}")
    return selection


def _mapping(data: Mapping[str, Any], key: str, where: str) -> Mapping[str, Any]:
    value = data.get(key) or {}
    if not isinstance(value, Mapping):
        raise ConfigError(f"{where}.{key}: expected a mapping, got {value!r}")
    return value


def _control_section(data: Mapping[str, Any], key: str, where: str) -> dict[str, Any]:
    values = dict(_mapping(data, key, where))
    reject_unknown(values, set(ControllerConfig.keys()), f"{where}.{key}")
    return values


def _constraints(guidance: Mapping[str, Any], where: str) -> dict[str, Any]:
    wc = f"{where}.constraints"
    raw = _mapping(guidance, "constraints", where)
    reject_unknown(raw, set(_CONSTRAINT_KEYS), wc)
    out: dict[str, Any] = {}
    for key, value in raw.items():
        if key == "max_thrust_tilt_deg" and value == ATTITUDE_LIMIT:
            out[key] = ATTITUDE_LIMIT
        else:
            out[key] = number(raw, key, wc, allow_none=True)
    numeric = {k: v for k, v in out.items() if v != ATTITUDE_LIMIT}
    errors = PathConstraints(**numeric).errors()
    if errors:
        raise ConfigError(f"{where}.{errors[0]}")
    return out
