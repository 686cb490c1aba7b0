"""Re-planning from a state in flight (lander_guidance.replan).

From a state on the release plan, a re-plan must return the rest of that plan. Tolerances:

* on the release plan's own grid (15 nodes/s, node counts not rounded, so the re-plan's nodes
  are the release plan's remaining nodes) the only difference is where the thrust bounds of
  eq. 15 are linearised: about the current mass instead of the wet-mass profile. The release
  linearisation is the more conservative one (for a tangent of the convex e^-z, and for the
  second-order expansion of the lower bound, an expansion point nearer the true log-mass is
  looser), so the rest of the release plan is feasible for the re-plan: the re-plan needs no
  more propellant than the plan has left (measured 0 to 0.014 % less) and its path differs by
  at most 0.18 m (measured) where the plan rides a thrust bound. Asserted: propellant to go
  within 0.05 % and never above the plan's by more than 1e-5, positions within 0.3 m.
* at the re-plan's default 5 nodes/s the grid is coarser: propellant to go within 0.05 %
  (measured 0.016 %), positions within 0.5 m (measured 0.22 m), the path evaluated between
  its nodes at the release plan's node times (sample_path).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from guidance_cases import PAPER_VEHICLE, TARGET_M, paper_problem

from lander_core.types import GuidanceStatus
from lander_guidance import GuidancePlanner, resimulate
from lander_guidance.replan import (
    CERTIFY_SOLVER,
    FlightState,
    Replanner,
    ReplanOptions,
    SearchRule,
    ShorterTimes,
)
from lander_guidance.sampling import resample_path, sample_path
from lander_guidance.search import GuidanceResult
from lander_guidance.socp import Objective, SolverSettings, SolveStatus

pytestmark = pytest.mark.pure

#: the wall-clock budget of a re-plan is a safety net, not behaviour under test: far out of
#: reach here, so that a loaded machine cannot change a result (one test sets it on purpose)
#: the re-plan's grid, 5 nodes/s, without its node cap: how the paper's problem agrees with its
#: release plan is a property of the grid (the cap, a coarser grid for a long time to go, is
#: tested on its own below)
DEFAULT = ReplanOptions(time_budget_s=60.0, max_nodes=None)
CAPPED = replace(DEFAULT, max_nodes=ReplanOptions().max_nodes)
SAME_GRID = replace(DEFAULT, nodes_per_second=15.0, node_count_step=1, min_nodes=3)
R0S = [(40.0, 40.0, 60.0), (40.0, 80.0, 100.0)]
RESERVE_KG = PAPER_VEHICLE.dry_mass_kg + 0.3 * PAPER_VEHICLE.propellant_kg


@pytest.fixture(scope="module")
def releases():
    planner = GuidancePlanner()
    return {r0: planner.plan(paper_problem(r0)) for r0 in R0S}


@pytest.fixture(scope="module")
def replanners(releases):
    out = {}
    for r0 in R0S:
        for label, opts in (("same grid", SAME_GRID), ("default", DEFAULT)):
            out[(r0, label)] = Replanner(paper_problem(r0), opts)
        # the default re-plans as a service would run them: every build made before flight (the
        # same-grid ones build on demand: at 15 nodes/s unrounded every node count is a build)
        out[(r0, "default")].prepare(releases[r0].path.t_f_s)
    return out


def _on_plan(path, k: int) -> FlightState:
    return FlightState(path.pos_world_m[k], path.vel_world_m_s[k], float(path.mass_kg[k]))


def _tail_agreement(result, path, k: int):
    t_now = path.t_s[k]
    tail_kg = path.mass_kg[k] - path.mass_kg[-1]
    sample = sample_path(result.path, path.t_s[k:] - t_now)
    dev_m = np.max(np.linalg.norm(sample.pos_world_m - path.pos_world_m[k:], axis=1))
    return result.fuel_kg, tail_kg, dev_m


@pytest.mark.parametrize("r0", R0S)
@pytest.mark.parametrize("fraction", [0.0, 0.25, 0.5, 0.75, 0.95])
def test_a_resolve_on_the_plans_own_grid_returns_the_rest_of_the_plan(
    releases, replanners, r0, fraction
):
    path = releases[r0].path
    k = int(round(fraction * (path.n_nodes - 1)))
    t_go = path.t_f_s - path.t_s[k]
    result = replanners[(r0, "same grid")].resolve(_on_plan(path, k), t_go)
    assert result.status is GuidanceStatus.OPTIMAL, result.reason
    assert result.n_nodes == path.n_nodes - k  # the plan's remaining nodes
    np.testing.assert_allclose(result.path.t_s, path.t_s[k:] - path.t_s[k], atol=1e-9)
    fuel, tail, dev = _tail_agreement(result, path, k)
    assert fuel == pytest.approx(tail, rel=5e-4)
    assert fuel <= tail * (1.0 + 1e-5)
    assert dev < 0.3
    # the current mass is the initial mass; the reserve of the release plan still holds
    assert result.path.mass_kg[0] == pytest.approx(path.mass_kg[k], rel=1e-9)
    assert result.final_mass_kg >= RESERVE_KG - 1e-6
    np.testing.assert_allclose(result.path.pos_world_m[-1], TARGET_M, atol=1e-5)


def _fresh(replanners, r0, options=DEFAULT) -> Replanner:
    """A re-planner of its own (no search behind it) on the builds of the default one."""
    return Replanner(paper_problem(r0), options, replanners[(r0, "default")].planner)


@pytest.mark.parametrize("r0", R0S)
@pytest.mark.parametrize("fraction", [0.0, 0.3, 0.6, 0.9])
def test_a_replan_on_the_plan_keeps_the_time_left_in_one_solve(releases, replanners, r0, fraction):
    # mid-flight, after a search that kept its time: the time left lands and is kept
    release = releases[r0]
    path = release.path
    k = int(round(fraction * (path.n_nodes - 1)))
    t_go = path.t_f_s - path.t_s[k]
    rp = _fresh(replanners, r0)
    rp.last_shift_s = 0.0
    result = rp.replan(_on_plan(path, k), path.t_s[k], release)
    assert result.status is GuidanceStatus.OPTIMAL, result.reason
    assert len(result.probes) == 1 and result.t_f_s == t_go
    assert result.n_nodes == rp.options.node_count(t_go + rp.options.search_extend_step_s)
    assert rp.last_shift_s == 0.0
    fuel, tail, dev = _tail_agreement(result, path, k)
    assert fuel == pytest.approx(tail, rel=5e-4)
    assert dev < 0.5
    fixed = rp.resolve(_on_plan(path, k), t_go)
    assert fixed.ok and fixed.n_nodes == rp.options.node_count(t_go)


@pytest.mark.parametrize("r0", R0S)
def test_the_first_replan_of_a_flight_also_tries_shorter_times(releases, replanners, r0):
    release = releases[r0]
    path = release.path
    k = path.n_nodes // 4
    t_go = path.t_f_s - path.t_s[k]
    rp = _fresh(replanners, r0)
    assert rp.last_shift_s is None
    result = rp.replan(_on_plan(path, k), path.t_s[k], release)
    assert result.status is GuidanceStatus.OPTIMAL, result.reason
    first, second = result.probes[0], result.probes[1]
    assert first.t_f_s == t_go and SolveStatus(first.status) is SolveStatus.OPTIMAL
    assert second.t_f_s == pytest.approx(t_go - rp.options.search_half_width_s)
    assert all(p.t_f_s <= t_go for p in result.probes)  # never longer: the time left landed
    # the shortest time that landed is kept, at no more propellant than the time left's
    landed = [p for p in result.probes if SolveStatus(p.status) is SolveStatus.OPTIMAL]
    assert result.t_f_s == min(p.t_f_s for p in landed)
    assert result.fuel_kg <= first.fuel_kg + 1e-9
    assert rp.last_shift_s == pytest.approx(result.t_f_s - t_go)


def test_a_search_that_lengthened_the_time_is_followed_by_one_that_tries_to_take_it_back(
    releases, replanners
):
    r0 = R0S[0]
    release = releases[r0]
    path = release.path
    rp = _fresh(replanners, r0)
    rp.last_shift_s = 0.0
    # 0.2 m/s more descent speed late in the flight: the time left does not land
    k = int(0.7 * (path.n_nodes - 1))
    off = replace(_on_plan(path, k), vel_world_m_s=path.vel_world_m_s[k] + [0.0, 0.0, -0.2])
    longer = rp.replan(off, path.t_s[k], release)
    assert longer.status is GuidanceStatus.OPTIMAL, longer.reason
    shift = rp.last_shift_s
    assert shift == pytest.approx(longer.t_f_s - (path.t_f_s - path.t_s[k])) and shift > 0.0
    # half a second later the vehicle is back on the release plan, ahead of the longer path:
    # the next search tries the time left less what the last one added, and it lands
    t1 = path.t_s[k] + 0.5
    s = sample_path(path, [t1])
    back = FlightState(s.pos_world_m[0], s.vel_world_m_s[0], float(s.mass_kg[0]))
    t_left = longer.t_f_s - 0.5
    again = rp.replan(back, 0.5, longer)
    assert again.status is GuidanceStatus.OPTIMAL, again.reason
    assert again.probes[0].t_f_s == pytest.approx(t_left)
    assert again.probes[1].t_f_s == pytest.approx(t_left - shift)
    assert SolveStatus(again.probes[1].status) is SolveStatus.OPTIMAL
    assert again.t_f_s <= t_left - shift + 1e-9


@pytest.mark.parametrize(
    ("rule", "n_probes"), [(ShorterTimes.NEVER, 1), (ShorterTimes.ALWAYS, 2)]
)  # fmt: skip
def test_shorter_times_never_and_always(releases, replanners, rule, n_probes):
    r0 = R0S[1]
    release = releases[r0]
    path = release.path
    k = path.n_nodes // 2
    rp = _fresh(replanners, r0, replace(DEFAULT, shorter_times=rule))
    rp.last_shift_s = 0.0  # mid-flight, after a search that kept its time
    result = rp.replan(_on_plan(path, k), path.t_s[k], release)
    assert result.status is GuidanceStatus.OPTIMAL, result.reason
    assert len(result.probes) >= n_probes
    if rule is ShorterTimes.NEVER:
        assert len(result.probes) == 1
    else:
        assert result.probes[1].t_f_s < result.probes[0].t_f_s


def test_the_golden_section_rule_searches_a_window_around_the_time_left(releases, replanners):
    r0 = R0S[0]
    release = releases[r0]
    path = release.path
    k = path.n_nodes // 3
    t_go = path.t_f_s - path.t_s[k]
    golden = replace(DEFAULT, search_rule=SearchRule.GOLDEN, search_half_width_s=0.3,
                     search_probes=5)  # fmt: skip
    rp = _fresh(replanners, r0, golden)
    result = rp.replan(_on_plan(path, k), path.t_s[k], release)
    assert result.status is GuidanceStatus.OPTIMAL, result.reason
    # the plan was optimal: the window's search keeps the time left to its tolerance
    assert result.t_f_s == pytest.approx(t_go, abs=golden.t_f_tolerance_s)
    assert 1 < len(result.probes) <= golden.search_probes
    times = [p.t_f_s for p in result.probes]
    assert min(times) == pytest.approx(t_go - 0.3) and max(times) == pytest.approx(t_go + 0.3)


def test_node_counts_by_hand():
    opts = ReplanOptions(nodes_per_second=5.0, node_count_step=8, min_nodes=9, max_nodes=None)
    # 12.85 s at 5 nodes/s: 64.25 intervals -> 65 -> the next multiple of 8 is 72 -> 73 nodes
    assert opts.node_count(12.85) == 73
    assert opts.node_count(12.8) == 65  # exactly 64 intervals
    assert opts.node_count(0.3) == 9  # never below min_nodes
    assert opts.node_count(1e-3) == 9
    capped = replace(opts, max_nodes=25)
    assert capped.node_count(12.85) == 25  # 1.87 nodes/s
    assert capped.node_count(4.8) == 25  # 24 intervals at 5 nodes/s: the cap's edge
    assert capped.node_count(4.81) == 25  # 33 at 5 nodes/s, capped
    assert capped.node_count(3.1) == 17
    assert capped.node_count(0.3) == 9
    assert ReplanOptions().max_nodes == 25  # the default re-plans at most at 25 nodes


def test_a_short_time_left_uses_the_minimum_node_count(releases, replanners):
    r0 = R0S[0]
    path = releases[r0].path
    k = path.n_nodes - 6  # a third of a second before touchdown
    result = replanners[(r0, "default")].resolve(_on_plan(path, k), path.t_f_s - path.t_s[k])
    assert result.status is GuidanceStatus.OPTIMAL, result.reason
    assert result.n_nodes == ReplanOptions().min_nodes
    np.testing.assert_allclose(result.path.pos_world_m[-1], TARGET_M, atol=1e-5)


def test_the_propellant_bound_is_what_is_left_of_the_allowance(releases, replanners):
    r0 = R0S[1]
    path = releases[r0].path
    rp = replanners[(r0, "default")]
    k = path.n_nodes // 2
    state = _on_plan(path, k)
    t_go = path.t_f_s - path.t_s[k]
    # a tank lighter than the plan's by more than the propellant the rest of the flight needs
    # beyond the reserve: no landing within the allowance
    spent = replace(state, mass_kg=RESERVE_KG + 0.5 * (path.mass_kg[k] - path.mass_kg[-1]))
    result = rp.resolve(spent, t_go)
    assert result.status is not GuidanceStatus.OPTIMAL
    if result.path is not None:  # a minimum-landing-error plan still keeps the reserve
        assert result.final_mass_kg >= RESERVE_KG - 1e-6
    # at the reserve, nothing is left
    empty = rp.resolve(replace(state, mass_kg=RESERVE_KG), t_go)
    assert empty.status is GuidanceStatus.INFEASIBLE
    assert "state.mass_kg" in empty.reason and "allowance" in empty.reason


def _hover_state(z_below_floor_m: float) -> FlightState:
    mass = RESERVE_KG + 300.0
    pos = TARGET_M + np.array([2.0, 0.0, -z_below_floor_m])
    return FlightState(pos, np.zeros(3), mass)


def test_a_start_slightly_below_the_altitude_floor_is_lifted_onto_it(replanners):
    rp = replanners[(R0S[0], "default")]
    result = rp.resolve(_hover_state(0.01), 3.0)
    assert result.status is GuidanceStatus.OPTIMAL, result.reason
    assert "lifted 0.01 m" in result.reason
    assert result.path.pos_world_m[0, 2] == pytest.approx(TARGET_M[2], abs=1e-9)
    assert result.path.pos_world_m[:, 2].min() >= TARGET_M[2] - 1e-6
    np.testing.assert_allclose(result.path.pos_world_m[0, :2], TARGET_M[:2] + [2.0, 0.0])


def test_a_start_far_below_the_altitude_floor_is_infeasible(replanners):
    rp = replanners[(R0S[0], "default")]
    result = rp.resolve(_hover_state(0.2), 3.0)
    assert result.status is GuidanceStatus.INFEASIBLE
    assert "state.pos_world_m" in result.reason and "altitude floor" in result.reason
    assert result.path is None


def test_a_state_that_cannot_land_is_reported_not_raised(replanners):
    rp = replanners[(R0S[0], "default")]
    far = FlightState(np.array([200.0, 200.0, 80.0]), np.array([0.0, 0.0, -20.0]), 2400.0)
    result = rp.resolve(far, 1.0)
    assert result.status is GuidanceStatus.INFEASIBLE
    assert result.path is None and math.isnan(result.fuel_kg)
    assert result.probes  # it tried


def test_a_replan_off_the_plan_needs_more_time_and_finds_it(releases, replanners):
    # Late in the flight the plan brakes at full thrust; 0.2 m/s more descent speed cannot be
    # absorbed in the time left, but it can in a little more.
    r0 = R0S[0]
    release = releases[r0]
    path = release.path
    rp = replanners[(r0, "default")]
    k = int(0.7 * (path.n_nodes - 1))
    state = replace(_on_plan(path, k), vel_world_m_s=path.vel_world_m_s[k] + [0.0, 0.0, -0.2])
    t_go = path.t_f_s - path.t_s[k]
    assert rp.resolve(state, t_go).status is not GuidanceStatus.OPTIMAL
    result = rp.replan(state, path.t_s[k], release)
    assert result.status is GuidanceStatus.OPTIMAL, result.reason
    assert t_go < result.t_f_s <= t_go + rp.options.search_extend_s
    assert SolveStatus(result.probes[0].status) is not SolveStatus.OPTIMAL  # time left failed


def test_a_solver_failure_is_a_status(releases):
    r0 = R0S[0]
    path = releases[r0].path
    starved = SolverSettings(solvers=("ECOS",), max_iters=1)
    rp = Replanner(
        paper_problem(r0),
        replace(DEFAULT, solver=starved, certify_solver=starved, probe_solver=starved),
    )
    result = rp.replan(_on_plan(path, 10), path.t_s[10], releases[r0])
    assert result.status is GuidanceStatus.ERROR
    assert "solver failure" in result.reason


def test_an_internal_error_is_a_status(releases, monkeypatch):
    r0 = R0S[0]
    path = releases[r0].path
    rp = Replanner(paper_problem(r0), DEFAULT)

    def broken(*args, **kwargs):
        raise RuntimeError("boom")

    monkeypatch.setattr(rp.planner, "socp", broken)
    result = rp.resolve(_on_plan(path, 10), 5.0)
    assert result.status is GuidanceStatus.ERROR
    assert "internal error" in result.reason and "boom" in result.reason


@pytest.mark.parametrize(
    ("state", "t_now_s", "field"),
    [
        (FlightState(np.array([0.0, np.nan, 50.0]), np.zeros(3), 2000.0), 1.0,
         "state.pos_world_m"),
        (FlightState(np.zeros(2), np.zeros(3), 2000.0), 1.0, "state.pos_world_m"),
        (FlightState(np.array([0.0, 0.0, 50.0]), np.array([0.0, np.inf, 0.0]), 2000.0), 1.0,
         "state.vel_world_m_s"),
        (FlightState(np.array([0.0, 0.0, 50.0]), np.zeros(3), 3000.0), 1.0, "state.mass_kg"),
        (FlightState(np.array([0.0, 0.0, 50.0]), np.zeros(3), 500.0), 1.0, "state.mass_kg"),
        (FlightState(np.array([0.0, 0.0, 50.0]), np.zeros(3), math.nan), 1.0, "state.mass_kg"),
        (None, 1.0, "state"),
        (FlightState(np.array([0.0, 0.0, 50.0]), np.zeros(3), 2000.0), 99.0, "t_now_s"),
        (FlightState(np.array([0.0, 0.0, 50.0]), np.zeros(3), 2000.0), math.nan, "t_now_s"),
    ],
)  # fmt: skip
def test_bad_input_names_the_field(releases, replanners, state, t_now_s, field):
    r0 = R0S[0]
    result = replanners[(r0, "default")].replan(state, t_now_s, releases[r0])
    assert result.status is GuidanceStatus.INVALID_REQUEST
    assert result.reason.startswith(field + ":") or f"; {field}:" in result.reason


def test_a_previous_result_without_a_path_is_bad_input(replanners):
    state = FlightState(np.array([0.0, 0.0, 50.0]), np.zeros(3), 2000.0)
    failed = GuidanceResult(GuidanceStatus.INFEASIBLE, "nothing")
    result = replanners[(R0S[0], "default")].replan(state, 1.0, failed)
    assert result.status is GuidanceStatus.INVALID_REQUEST
    assert result.reason.startswith("previous:")


@pytest.mark.parametrize(
    ("options", "field"),
    [
        (ReplanOptions(nodes_per_second=0.0), "replan_options.nodes_per_second"),
        (ReplanOptions(min_nodes=2), "replan_options.min_nodes"),
        (ReplanOptions(max_nodes=8), "replan_options.max_nodes"),
        (ReplanOptions(max_nodes=30.0), "replan_options.max_nodes"),
        (ReplanOptions(min_nodes="9"), "replan_options.min_nodes"),
        (ReplanOptions(search_probes=0), "replan_options.search_probes"),
        (ReplanOptions(floor_tolerance_m=-1.0), "replan_options.floor_tolerance_m"),
        (ReplanOptions(certify_solver=SolverSettings(solvers=())),
         "replan_options.certify_solver.solvers"),
    ],
)  # fmt: skip
def test_bad_options_name_the_field(options, field):
    with pytest.raises(ValueError, match=field.replace(".", r"\.")):
        Replanner(paper_problem(), options)


def test_a_bad_release_problem_names_the_field():
    bad = paper_problem(vehicle=replace(PAPER_VEHICLE, dry_mass_kg=-1.0))
    with pytest.raises(ValueError, match=r"vehicle\.dry_mass_kg"):
        Replanner(bad)


def test_prepare_leaves_no_build_for_the_flight(releases):
    r0 = R0S[1]
    release = releases[r0]
    path = release.path
    rp = Replanner(paper_problem(r0), DEFAULT)
    rp.prepare(path.t_f_s)
    builds = 0
    for k in range(0, path.n_nodes - 5, 15):
        result = rp.replan(_on_plan(path, k), path.t_s[k], release)
        assert result.ok, result.reason
        builds += result.n_builds
    # 0.5 m/s more descent speed halfway: no pinpoint landing (the plan brakes at the thrust
    # bound), so the minimum-landing-error fallback runs; it was prepared too
    k = path.n_nodes // 2
    fast_down = replace(_on_plan(path, k), vel_world_m_s=path.vel_world_m_s[k] + [0, 0, -0.5])
    fallback = rp.replan(fast_down, path.t_s[k], release)
    assert any(SolveStatus(p.status) is not SolveStatus.OPTIMAL for p in fallback.probes)
    assert {p.objective for p in fallback.probes} > {Objective.MIN_FUEL}
    builds += fallback.n_builds
    assert builds == 0


def test_fast_and_reference_solvers_give_the_same_replan(releases):
    r0 = R0S[0]
    release = releases[r0]
    path = release.path
    fast = Replanner(paper_problem(r0), DEFAULT)
    reference = Replanner(
        paper_problem(r0),
        replace(
            DEFAULT,
            solver=CERTIFY_SOLVER,
            certify_solver=CERTIFY_SOLVER,
            probe_solver=CERTIFY_SOLVER,
        ),
    )
    rng = np.random.default_rng(5)
    for k in (20, 60, 100):
        state = FlightState(
            path.pos_world_m[k] + rng.uniform(-0.2, 0.2, 3), path.vel_world_m_s[k],
            float(path.mass_kg[k]),
        )  # fmt: skip
        a = fast.replan(state, path.t_s[k], release)
        b = reference.replan(state, path.t_s[k], release)
        assert a.status is b.status, (a.reason, b.reason)
        if b.ok:
            assert a.fuel_kg == pytest.approx(b.fuel_kg, rel=1e-3)
            assert a.t_f_s == pytest.approx(b.t_f_s, abs=1e-9)  # the same probes decided


# -- the path between its nodes ---------------------------------------------------------------


def _straight_path(u0, u1, h=2.0, sigma=(5.0, 5.0), masses=(1000.0, 990.0)):
    from lander_core.types import GuidancePath

    return GuidancePath(
        t_s=np.array([0.0, h]),
        pos_world_m=np.array([[0.0, 0.0, 10.0], [0.0, 0.0, 0.0]]),  # only node 0 is read
        vel_world_m_s=np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]]),
        accel_thrust_m_s2=np.array([u0, u1], dtype=float),
        mass_kg=np.array(masses),
        sigma_m_s2=np.array(sigma),
        gravity_m_s2=np.zeros(3),
    )


def test_sample_path_by_hand():
    # no gravity, u rising linearly from 0 to 6 m/s^2 along z over h = 2 s, v0 = (1, 0, 0):
    # at tau = 1 s, u = 3, v_z = 6 tau^2 / (2 h) = 1.5, z = 10 + 6 tau^3 / (6 h) = 10.5
    path = _straight_path([0.0, 0.0, 0.0], [0.0, 0.0, 6.0])
    s = sample_path(path, [1.0])
    np.testing.assert_allclose(s.accel_thrust_m_s2[0], [0.0, 0.0, 3.0])
    np.testing.assert_allclose(s.vel_world_m_s[0], [1.0, 0.0, 1.5])
    np.testing.assert_allclose(s.pos_world_m[0], [1.0, 0.0, 10.5])
    # constant sigma: log-mass is linear in time, so halfway the mass is the geometric mean
    assert s.mass_kg[0] == pytest.approx(math.sqrt(1000.0 * 990.0))
    # at the nodes themselves: the nodes' own values
    ends = sample_path(path, [0.0, 2.0])
    np.testing.assert_allclose(ends.mass_kg, [1000.0, 990.0])
    np.testing.assert_allclose(ends.accel_thrust_m_s2, path.accel_thrust_m_s2)


def test_a_resampled_plan_is_the_same_flight(releases):
    release = releases[R0S[0]]
    path = release.path
    again = resample_path(path, 15.0)  # the plan's own grid: the nodes come back
    np.testing.assert_allclose(again.pos_world_m, path.pos_world_m, atol=1e-9)
    np.testing.assert_allclose(again.mass_kg, path.mass_kg, rtol=1e-12)
    fine = resample_path(path, 60.0)
    assert fine.n_nodes == math.ceil(60.0 * path.t_f_s - 1e-9) + 1
    assert fine.t_f_s == pytest.approx(path.t_f_s)
    # flown at 60 Hz (force interpolated linearly between the finer nodes) it still lands
    resim = resimulate(fine, alpha_kg_per_n_s=PAPER_VEHICLE.alpha_kg_per_n_s)
    assert resim.final_pos_error_m < 0.05
    with pytest.raises(ValueError, match="nodes_per_second"):
        resample_path(path, 0.0)


def test_replans_chain_on_their_own_clocks(releases):
    # Each re-plan's path starts at the instant of its state; the next re-plan gives its time
    # on that path's clock. Flying the chain's first nodes from the release state must end
    # where the release plan ends.
    r0 = R0S[1]
    release = releases[r0]
    rp = Replanner(paper_problem(r0), DEFAULT)
    previous, t_start = release, 0.0
    for t in (1.0, 2.0, 3.5, 5.0, 8.0):
        s = sample_path(release.path, [t])
        state = FlightState(s.pos_world_m[0], s.vel_world_m_s[0], float(s.mass_kg[0]))
        result = rp.replan(state, t - t_start, previous)
        assert result.status is GuidanceStatus.OPTIMAL, result.reason
        assert result.path.t_s[0] == 0.0
        np.testing.assert_allclose(result.path.pos_world_m[0], state.pos_world_m, atol=1e-6)
        # the landing time stays the release plan's, to the search's tolerance
        assert t + result.t_f_s == pytest.approx(release.t_f_s, abs=rp.options.t_f_tolerance_s)
        previous, t_start = result, t
    np.testing.assert_allclose(previous.path.pos_world_m[-1], TARGET_M, atol=1e-5)


def test_the_time_budget_stops_the_search_after_the_probe_it_is_in(releases, replanners):
    r0 = R0S[0]
    release = releases[r0]
    path = release.path
    rp = replanners[(r0, "default")]
    tight = Replanner(paper_problem(r0), replace(DEFAULT, time_budget_s=1e-9), rp.planner)
    k = path.n_nodes // 3
    on_plan = tight.replan(_on_plan(path, k), path.t_s[k], release)
    assert on_plan.status is GuidanceStatus.OPTIMAL  # the time left landed: that plan is kept
    assert len(on_plan.probes) == 1
    off = replace(_on_plan(path, k), vel_world_m_s=path.vel_world_m_s[k] + [0.0, 0.0, -1.0])
    failed = tight.replan(off, path.t_s[k], release)
    assert failed.status is GuidanceStatus.INFEASIBLE
    assert "time budget" in failed.reason and len(failed.probes) == 1
