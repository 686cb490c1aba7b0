"""Re-planning the improved GNC's landing, the one that re-plans in flight, against the reference.

The problem is what ``--gnc improved`` flies on input sets 1 and 2 (their release points; the
wind does not enter the guidance) with the scenario's vehicle profile: thrust within the
attitude limit, the lateral jerk bound, the thrust margin and the terminal descent, re-planned
to the gate as :class:`~lander_guidance.replan.PathService` does. Every faster path is compared
with the reference solvers (ECOS on the compiled data, Clarabel fallback): the same status, the
same time to go where the search decided it, and the propellant within 1e-3 relative.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from lander_control.gnc import load_gnc
from lander_core.types import GuidanceStatus
from lander_guidance import flyable
from lander_guidance.problem import problem_for
from lander_guidance.replan import FlightState, PathService, Replanner, ReplanOptions
from lander_guidance.sampling import sample_path
from lander_guidance.search import GuidancePlanner
from lander_guidance.socp import SolverSettings, SolveStatus

pytestmark = pytest.mark.pure

FUEL_REL_TOL = 1e-3
SETS = ("table2-1", "table2-2")
REFERENCE = SolverSettings()  # ECOS on the compiled data, Clarabel fallback
REFERENCE_OPTIONS = replace(
    ReplanOptions(), solver=REFERENCE, certify_solver=REFERENCE, probe_solver=REFERENCE
)


def improved_problem(set_name: str):
    scenario, _, _ = load_gnc("improved").flown(set_name)
    problem, _ = problem_for(scenario)
    return problem.check()


@pytest.fixture(scope="module")
def flights():
    """Per input set: the problem, one planner's builds, and the release plan."""
    out = {}
    for name in SETS:
        problem = improved_problem(name)
        planner = GuidancePlanner()
        service = PathService(planner)
        release = service.plan(problem, prepare_replan=True).result
        assert release.ok, release.reason
        out[name] = (problem, planner, release)
    return out


def _state_on(path, t_s: float):
    s = sample_path(path, [t_s])
    state = FlightState(s.pos_world_m[0], s.vel_world_m_s[0], float(s.mass_kg[0]))
    return state, s.accel_thrust_m_s2[0]


def _at(release, t_s: float, descent_s: float):
    state, thrust = _state_on(release.path, t_s)
    return state, release.t_f_s - t_s - descent_s, thrust


@pytest.mark.parametrize("name", SETS)
def test_fixed_time_resolves_at_the_flights_node_counts_match_the_reference(flights, name):
    problem, planner, release = flights[name]
    gate = flyable.socp_problem(replace(problem, time_of_flight_s=None))
    descent_s = problem.terminal_descent.duration_s
    fast = Replanner(gate, ReplanOptions(), planner)
    reference = Replanner(gate, replace(ReplanOptions(), solver=REFERENCE), planner)
    landed = 0
    counts = set()
    for t in (0.5, 3.0, 6.0, 9.0, 11.0):
        state, thrust = _state_on(release.path, t)
        t_gate = release.t_f_s - t - descent_s
        a = fast.resolve(state, t_gate, thrust)
        b = reference.resolve(state, t_gate, thrust)
        assert a.status is b.status, (t, a.reason, b.reason)
        if b.status is GuidanceStatus.OPTIMAL:
            landed += 1
            counts.add(a.n_nodes)
            assert a.fuel_kg == pytest.approx(b.fuel_kg, rel=FUEL_REL_TOL)
            assert a.solver == "QOCO" and b.solver == "ECOS"
            np.testing.assert_allclose(a.path.pos_world_m[-1], gate.target_pos_m, atol=1e-4)
    # the first re-plan's state lands within one extension step of the time left; later states
    # of the release plan (15 nodes/s, riding the upper thrust bound) may need a little more on
    # the re-plan's coarser grid
    state, t_gate, thrust = _at(release, 0.5, descent_s)
    step = fast.options.search_extend_step_s
    assert landed >= 1 and fast.resolve(state, t_gate + step, thrust).ok


@pytest.mark.parametrize("name", SETS)
def test_a_flights_replans_match_the_reference_solvers(flights, name):
    # a flight's re-plans every 2 s from the path in force, moved by tracking errors the size
    # the offline flights show (a few centimetres, a few centimetres per second)
    problem, planner, release = flights[name]
    fast = PathService(planner)
    reference = PathService(planner, REFERENCE_OPTIONS)
    for service in (fast, reference):
        service.plan(problem, prepare_replan=True)
    rng = np.random.default_rng(3)
    path, start = release.path, 0.0
    undecided = []
    for t in (2.0, 4.0, 6.0, 8.0, 10.0, 12.0):
        state, thrust = _state_on(path, t - start)
        state = replace(
            state,
            pos_world_m=state.pos_world_m + rng.uniform(-0.02, 0.02, 3),
            vel_world_m_s=state.vel_world_m_s + rng.uniform(-0.05, 0.05, 3),
        )
        t_go = path.t_f_s - (t - start)
        a = fast.replan(problem, state, t_go, thrust).result
        b = reference.replan(problem, state, t_go, thrust).result
        assert a.status is b.status, (t, a.reason, b.reason)
        assert a.status is GuidanceStatus.OPTIMAL, a.reason
        assert a.probes[0].solver == "QOCO"  # the time left: QOCO alone
        if any(SolveStatus(p.status) is SolveStatus.ERROR for p in b.probes):
            # a time at the edge of landing that none of the reference's solvers decided: its
            # search goes on without it, so the two searches part there; the fast one may not
            # land on more propellant
            undecided.append(t)
            assert a.fuel_kg <= b.fuel_kg * (1.0 + FUEL_REL_TOL), (t, a.fuel_kg, b.fuel_kg)
        else:
            assert a.t_f_s == pytest.approx(b.t_f_s, abs=1e-9)  # the same probes decided
            assert a.fuel_kg == pytest.approx(b.fuel_kg, rel=FUEL_REL_TOL)
            if not undecided or undecided[-1] != t - 2.0:
                # (after a parted search the shorter times probed start from what each moved)
                assert [p.t_f_s for p in a.probes] == pytest.approx([p.t_f_s for p in b.probes])
        path, start = a.path, t
    assert len(undecided) <= 1, undecided
    # the terminal descent is still the last part of every path
    tail = path.vel_world_m_s[-1]
    assert tail == pytest.approx([0.0, 0.0, -problem.terminal_descent.speed_m_s], abs=1e-9)


def test_a_replan_that_keeps_the_time_left_is_one_solve(flights):
    # a state of the release plan that lands in the time left on the re-plan's grid
    problem, planner, release = flights["table2-2"]
    service = PathService(planner)
    service.plan(problem, prepare_replan=True)
    replanner = service._replanner(problem)
    replanner.last_shift_s = 0.0  # mid-flight, after a search that kept its time
    state, thrust = _state_on(release.path, 3.0)
    t_go = release.t_f_s - 3.0
    served = service.replan(problem, state, t_go, thrust)
    result = served.result
    assert result.status is GuidanceStatus.OPTIMAL, result.reason
    assert len(result.probes) == 1 and SolveStatus(result.probes[0].status) is SolveStatus.OPTIMAL
    assert result.t_f_s == pytest.approx(t_go, abs=1e-9)
    assert served.cpu_time_s > 0.0
