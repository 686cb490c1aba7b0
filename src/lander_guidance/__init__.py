"""Fuel-optimal powered-descent guidance: the paper's Problem 2 as a DPP cvxpy SOCP.

Pure core (no rclpy). The entry points a caller needs:

* :class:`GuidanceProblem` (with :class:`Vehicle`, :class:`PathConstraints`,
  :class:`Discretisation`, :class:`TerminalDescent`, all from :mod:`lander_core.problem`),
  :func:`load_problem` and ``GuidanceProblem.validate()``;
* :class:`GuidancePlanner` (keeps the built cvxpy problems) and its ``plan(problem, options)``,
  or the one-shot :func:`plan`; both return a :class:`GuidanceResult` and never raise;
* :func:`resimulate`, an independent scipy check of a planned path.
"""

from lander_guidance.problem import (
    Discretisation,
    GuidanceProblem,
    PathConstraints,
    ProblemError,
    TerminalDescent,
    Vehicle,
    load_problem,
    problem_from_dict,
)
from lander_guidance.resim import Resimulation, resimulate
from lander_guidance.result import GuidanceOptions, GuidanceResult, Probe
from lander_guidance.search import GuidancePlanner, plan, time_of_flight_bracket
from lander_guidance.socp import LandingSocp, Objective, SolverSettings, SolveStatus

__all__ = [
    "Discretisation",
    "GuidanceOptions",
    "GuidancePlanner",
    "GuidanceProblem",
    "GuidanceResult",
    "LandingSocp",
    "Objective",
    "PathConstraints",
    "Probe",
    "ProblemError",
    "Resimulation",
    "SolveStatus",
    "SolverSettings",
    "TerminalDescent",
    "Vehicle",
    "load_problem",
    "plan",
    "problem_from_dict",
    "resimulate",
    "time_of_flight_bracket",
]
