"""The guidance problem as the guidance core takes it, and loading one from a file.

The dataclasses (:class:`GuidanceProblem`, :class:`Vehicle`, :class:`PathConstraints`,
:class:`Discretisation`) live in :mod:`lander_core.problem`, next to the rule that fills in what a
file or a request leaves out; files are read by the one scenario parser,
:mod:`lander_core.scenario`. A problem file (``config/problems/*.yaml``) gives its own guidance
``vehicle``; a scenario file (``config/scenarios/*.yaml``) names a vehicle profile, or leaves it
to the caller. Bad input raises :class:`ProblemError`, which is
:class:`~lander_core.validate.ConfigError`, naming the field.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

from lander_core.problem import (
    PAPER_NODES_PER_SECOND,
    Discretisation,
    GuidanceProblem,
    PathConstraints,
    ProblemError,
    TerminalDescent,
    Vehicle,
)
from lander_core.profile import DEFAULT_PROFILE, load_profile
from lander_core.scenario import Scenario, load_scenario, scenario_from_dict
from lander_core.validate import ConfigError

__all__ = [
    "DEFAULT_PROFILE",
    "PAPER_NODES_PER_SECOND",
    "Discretisation",
    "GuidanceProblem",
    "PathConstraints",
    "ProblemError",
    "TerminalDescent",
    "Vehicle",
    "load_problem",
    "problem_for",
    "problem_from_dict",
]


def problem_for(
    scenario: Scenario, profile: str | None = None, *, default_profile: str = DEFAULT_PROFILE
) -> tuple[GuidanceProblem, str | None]:
    """The (unchecked) problem of a scenario or problem file and the profile planned for.

    ``profile`` overrides the file's profile, ``default_profile`` is used when neither names one.
    A problem file's own vehicle uses no profile (``None`` is returned); naming one for it is an
    error.
    """
    if scenario.vehicle is not None:
        if profile:
            raise ConfigError(
                f"scenario {scenario.name!r} gives its own vehicle: no profile applies "
                f"(got {profile!r})"
            )
        return scenario.guidance_problem(None), None
    name = scenario.profile_name(profile, default=default_profile)
    return scenario.guidance_problem(load_profile(name)), name


def load_problem(
    path: str | os.PathLike[str], *, default_profile: str = DEFAULT_PROFILE
) -> GuidanceProblem:
    """Read and check a problem or scenario file (a path or a shipped scenario name).

    ``default_profile`` is used when the file names neither ``vehicle`` nor ``profile``.
    """
    problem, _ = problem_for(load_scenario(path), default_profile=default_profile)
    return problem.check()


def problem_from_dict(
    data: Mapping[str, Any],
    *,
    name: str = "",
    base_dir: Path | None = None,
    default_profile: str = DEFAULT_PROFILE,
) -> GuidanceProblem:
    """Read and check a parsed problem or scenario file; ``name`` overrides the file's."""
    scenario = scenario_from_dict(dict(data), base_dir=base_dir)
    problem, _ = problem_for(scenario, default_profile=default_profile)
    if name:
        problem = replace(problem, name=name)
    return problem.check()
