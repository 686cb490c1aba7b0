"""ROS parameters declared from a YAML file of defaults (``/**: ros__parameters:`` layout).

A node declares every parameter its defaults file names, with that default and its type, so a user
overrides any of them with ``--ros-args -p name:=value`` or ``--params-file``; the node then builds
its validated config dataclass from :func:`declare_from_file`'s result. The file is the only home
of those defaults: a parameter the node reads must be in it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lander_core import files
from lander_core.profile import VehicleProfile, load_profile
from lander_core.scenario import DEFAULT_SCENARIO, Scenario, load_scenario
from lander_core.types import RunMode
from lander_core.validate import ConfigError

#: The parameter file of what the simulator and the controller of one run share.
COMMON_FILE = "common"


def defaults_from_file(name_or_path: str | Path) -> dict[str, Any]:
    """The ``ros__parameters`` mapping of a node parameter file (shipped name or path)."""
    return files.node_parameters(name_or_path)


def declare_from_file(node, *names_or_paths: str | Path) -> dict[str, Any]:
    """Declare the parameters of the files on ``node``; return their values (overrides applied).

    A parameter named by two of the files is an error.
    """
    values: dict[str, Any] = {}
    for source in names_or_paths:
        defaults = defaults_from_file(source)
        twice = sorted(set(defaults) & set(values))
        if twice:
            raise ConfigError(f"{source}: parameter {twice[0]} is declared by another file too")
        values.update(declare_values(node, defaults, where=str(source)))
    return values


def declare_values(node, defaults: dict[str, Any], *, where: str) -> dict[str, Any]:
    """Declare each parameter of ``defaults`` on ``node`` with that default (an override given on
    the command line wins); return the values."""
    values: dict[str, Any] = {}
    for name, default in defaults.items():
        if default is None:
            raise ConfigError(f"{where}: parameter {name} needs a typed default, not null")
        values[name] = node.declare_parameter(name, default).value
    return values


@dataclass(frozen=True)
class RunChoice:
    """What a run flies, from the parameters of ``common.yaml``."""

    scenario: Scenario
    profile_name: str
    profile: VehicleProfile
    mode: RunMode
    gnc: str  # the GNC selection's name or path (lander_control.gnc)
    time_of_flight: str = "scenario"  # the run's choice (the GNC may fly its own for "scenario")


def run_choice(params: dict[str, Any], where: str) -> RunChoice:
    """Take ``scenario``, ``profile``, ``mode``, ``time_of_flight`` and ``gnc`` out of a node's
    ``params`` and load the first four (the GNC only matters to the controller, which loads it).

    An empty scenario is :data:`~lander_core.scenario.DEFAULT_SCENARIO`; an empty profile is the
    scenario's, else :data:`~lander_core.profile.DEFAULT_PROFILE` (``Scenario.profile_name``);
    the scenario flies the time of flight ``time_of_flight`` names
    (:meth:`~lander_core.scenario.Scenario.with_time_of_flight`).
    """
    mode = RunMode.parse(params.pop("mode"), f"{where}.mode")
    scenario = load_scenario(params.pop("scenario") or DEFAULT_SCENARIO)
    time_of_flight = params.pop("time_of_flight")
    try:
        scenario = scenario.with_time_of_flight(time_of_flight)
    except ConfigError as exc:
        raise ConfigError(f"{where}.{exc}") from None
    profile_name = scenario.profile_name(params.pop("profile") or None)
    gnc = params.pop("gnc")
    return RunChoice(scenario, profile_name, load_profile(profile_name), mode, gnc, time_of_flight)
