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
        for name, default in defaults_from_file(source).items():
            if default is None:
                raise ConfigError(f"{source}: parameter {name} needs a typed default, not null")
            if name in values:
                raise ConfigError(f"{source}: parameter {name} is declared by another file too")
            values[name] = node.declare_parameter(name, default).value
    return values


@dataclass(frozen=True)
class RunChoice:
    """What a run flies, from the parameters of ``common.yaml``."""

    scenario: Scenario
    profile_name: str
    profile: VehicleProfile
    mode: RunMode


def run_choice(params: dict[str, Any], where: str) -> RunChoice:
    """Take ``scenario``, ``profile``, ``mode`` and ``time_of_flight`` out of a node's
    ``params`` and load them.

    An empty scenario is :data:`~lander_core.scenario.DEFAULT_SCENARIO`; an empty profile is the
    scenario's, else :data:`~lander_core.profile.DEFAULT_PROFILE` (``Scenario.profile_name``);
    the scenario flies the time of flight ``time_of_flight`` names
    (:meth:`~lander_core.scenario.Scenario.with_time_of_flight`).
    """
    mode = RunMode.parse(params.pop("mode"), f"{where}.mode")
    scenario = load_scenario(params.pop("scenario") or DEFAULT_SCENARIO)
    try:
        scenario = scenario.with_time_of_flight(params.pop("time_of_flight"))
    except ConfigError as exc:
        raise ConfigError(f"{where}.{exc}") from None
    profile_name = scenario.profile_name(params.pop("profile") or None)
    return RunChoice(scenario, profile_name, load_profile(profile_name), mode)
