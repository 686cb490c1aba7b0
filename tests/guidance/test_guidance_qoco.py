"""QOCO on the compiled data: how an attempt that finds no landing is told from one that failed.

QOCO has no infeasibility certificate. A re-plan's search sends its probes to QOCO alone and
reads a failure as "does not land" only when QOCO found no feasible point (it ran to its
iteration limit, or stopped with a primal residual above ``NO_POINT_RESIDUAL``); any other
failure goes to the certifying order. ECOS, which certifies infeasibility, is the reference.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from guidance_cases import paper_problem

from lander_guidance import qoco_direct
from lander_guidance.qoco_direct import NO_FEASIBLE_POINT, NO_POINT_RESIDUAL, STATIC_REG_P
from lander_guidance.replan import CERTIFY_SOLVER, PROBE_SOLVER
from lander_guidance.socp import LandingSocp, SolveStatus

pytestmark = pytest.mark.pure

#: 3 s from 60 m up, released at rest: no thrust profile within the bounds stops the vehicle
TOO_SHORT_S = 3.0
#: a time of flight that lands
LANDS_S = 12.0


@pytest.fixture(scope="module")
def socp() -> LandingSocp:
    return LandingSocp(25)


def test_a_time_too_short_is_no_feasible_point_for_qoco_and_infeasible_for_ecos(socp):
    problem = paper_problem()
    qoco = socp.solve(problem, TOO_SHORT_S, PROBE_SOLVER)
    assert qoco.status is SolveStatus.ERROR and qoco.solver == "QOCO"
    assert NO_FEASIBLE_POINT in qoco.note
    ecos = socp.solve(problem, TOO_SHORT_S, CERTIFY_SOLVER)
    assert ecos.status is SolveStatus.INFEASIBLE and ecos.solver == "ECOS"


def test_a_time_that_lands_is_solved_by_qoco_as_by_ecos(socp):
    problem = paper_problem()
    qoco = socp.solve(problem, LANDS_S, PROBE_SOLVER)
    ecos = socp.solve(problem, LANDS_S, CERTIFY_SOLVER)
    assert qoco.ok and qoco.solver == "QOCO", qoco.note
    assert ecos.ok and ecos.solver == "ECOS"
    assert qoco.fuel_kg == pytest.approx(ecos.fuel_kg, rel=1e-3)
    # QOCO is set up with the static regularisation of the module, not its own 1e-13
    assert socp._qoco._opts["kkt_static_reg_P"] == STATIC_REG_P


def test_residuals_are_measured_on_the_problem_data(socp):
    problem = paper_problem()
    socp.set_parameters(problem, LANDS_S)
    program = socp._qoco
    d, res = program.solve({"max_iters": 40, "abstol": 1e-7, "reltol": 1e-7})
    assert res.status == qoco_direct.QOCO_SOLVED
    solved = program.residuals(d, res)
    assert max(solved.values()) <= 1e-6
    # the same point stretched by 10 %: the equality constraints (dynamics, boundary values)
    # no longer hold, by far more than the no-point threshold
    stretched = SimpleNamespace(x=1.1 * np.asarray(res.x), y=res.y, z=res.z)
    assert program.residuals(d, stretched)["primal equality"] > 100 * NO_POINT_RESIDUAL
    bad = SimpleNamespace(x=np.full_like(np.asarray(res.x), np.nan), y=res.y, z=res.z)
    assert program.check(d, bad, 1e-6) == "not finite"


def test_a_solve_does_not_depend_on_a_failed_one_before_it():
    # a failed attempt leaves state in QOCO's workspace; the next solve sets QOCO up afresh, so
    # the answer is the one a fresh workspace gives, to the last bit
    problem = paper_problem()
    fresh = LandingSocp(25)
    fresh.solve(problem, 12.5, PROBE_SOLVER)
    expected = fresh.solve(problem, LANDS_S, PROBE_SOLVER)
    after = LandingSocp(25)
    after.solve(problem, 12.5, PROBE_SOLVER)
    assert after.solve(problem, TOO_SHORT_S, PROBE_SOLVER).status is SolveStatus.ERROR
    setups = after._qoco.n_setups
    got = after.solve(problem, LANDS_S, PROBE_SOLVER)
    assert after._qoco.n_setups == setups + 1
    assert got.ok and expected.ok
    np.testing.assert_array_equal(got.pos_world_m, expected.pos_world_m)
    assert got.fuel_kg == expected.fuel_kg
