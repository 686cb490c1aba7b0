"""A plan the vehicle can fly: the balanced thrust band and its margin, the lateral thrust rate,
and the terminal vertical descent, checked by hand figures and by re-simulating the whole path."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from guidance_cases import PAPER_GRAVITY_M_S2, TARGET_M, paper_problem
from numpy.testing import assert_allclose

from lander_core.problem import (
    TerminalDescent,
    Vehicle,
    balanced_lower_thrust_n,
    plan_thrust_bounds_n,
)
from lander_core.profile import load_profile
from lander_core.scenario import load_scenario
from lander_core.types import GuidanceStatus
from lander_guidance import PathConstraints, ProblemError, resimulate
from lander_guidance.flyable import descent_burn_factor, socp_problem
from lander_guidance.socp import thrust_tilt_deg

pytestmark = pytest.mark.pure

DESCENT = TerminalDescent(gate_height_m=2.0, speed_m_s=0.4)


def profile_problem(profile: str, set_name: str = "table2-1", **constraints):
    scenario = load_scenario(set_name)
    problem = scenario.guidance_problem(load_profile(profile))
    return replace(problem, constraints=replace(problem.constraints, **constraints))


@pytest.mark.parametrize("name", ["paper", "gfoldlander"])
def test_balanced_band_of_the_lower_thrusters_is_two_minimum_to_four_maximum(name):
    # four thrusters on the corners of a rectangle centred under C~_b, all along +Z: two diagonal
    # ones at equal thrust are the smallest balanced set, all four at full thrust the largest
    profile = load_profile(name)
    clip = profile.thrusters.clip
    lo, hi = balanced_lower_thrust_n(profile)
    assert lo == pytest.approx(2.0 * clip.min_on_n, rel=1e-9)
    assert hi == pytest.approx(4.0 * clip.max_n, rel=1e-9)
    vehicle = Vehicle.from_profile(profile)
    assert (vehicle.balanced_thrust_min_n, vehicle.balanced_thrust_max_n) == (lo, hi)


def test_plan_thrust_bounds_with_a_margin_for_both_profiles():
    # paper: rho = [7282.8, 24276] N, balanced band [14565.6, 97104] N: the margin raises the
    # lower bound to 1.1 x 14565.6 = 16022.16 N; the upper stays rho_2 (0.9 x 97104 is above it)
    paper = Vehicle.from_profile(load_profile("paper"))
    assert plan_thrust_bounds_n(paper, 0.1) == pytest.approx((16022.16, 24276.0))
    # gfoldlander: rho = [6989, 23296.68] N inside [1.1 x 698.9, 0.9 x 93186.72] N: unchanged
    gfold = Vehicle.from_profile(load_profile("gfoldlander"))
    assert plan_thrust_bounds_n(gfold, 0.1) == pytest.approx((6989.0, 23296.68))
    assert plan_thrust_bounds_n(gfold, None) == (gfold.thrust_min_n, gfold.thrust_max_n)


def test_a_margin_needs_a_profiles_geometry():
    problem = paper_problem(constraints=PathConstraints(thrust_margin=0.1))  # numbers only
    errors = problem.validate()
    needs = "constraints.thrust_margin: needs the thruster geometry"
    assert any(e.startswith(needs) for e in errors), errors
    assert PathConstraints(thrust_margin=0.5).errors() == [
        "constraints.thrust_margin: must be in [0, 0.5) or null, got 0.5"
    ]


def test_socp_problem_plans_to_the_gate_with_the_descents_reserve():
    problem = profile_problem("paper", thrust_margin=0.1)
    problem = replace(problem, terminal_descent=DESCENT).check()
    solved = socp_problem(problem)
    assert solved.terminal_descent is None and solved.constraints.thrust_margin is None
    assert_allclose(solved.target_pos_m, problem.target_pos_m + [0.0, 0.0, 2.0])
    assert_allclose(solved.target_vel_m_s, [0.0, 0.0, -0.4])
    assert (solved.vehicle.thrust_min_n, solved.vehicle.thrust_max_n) == pytest.approx(
        (16022.16, 24276.0)
    )
    # the gate's reserve, burned down by the 5 s hover descent, is the problem's reserve
    factor = math.exp(-0.0015 * 9.81 * 5.0)
    assert descent_burn_factor(problem) == pytest.approx(factor)
    assert solved.reserve_mass_kg * factor == pytest.approx(problem.reserve_mass_kg)
    # a fixed time of flight is the whole plan's
    fixed = socp_problem(replace(problem, time_of_flight_s=14.0))
    assert fixed.time_of_flight_s == pytest.approx(9.0)
    with pytest.raises(ProblemError, match="time_of_flight_s: 4 s leaves no time"):
        socp_problem(replace(problem, time_of_flight_s=4.0))


def test_descent_segment_by_hand():
    problem = paper_problem(terminal_descent=DESCENT)
    gate = plan_with(problem, DESCENT, t_f=17.0)  # 12 s to the gate, then 5 s down
    assert gate.status is GuidanceStatus.OPTIMAL, gate.reason
    path = gate.path
    t, pos, vel, u, mass = (path.t_s, path.pos_world_m, path.vel_world_m_s,
                            path.accel_thrust_m_s2, path.mass_kg)  # fmt: skip
    # the descent: 5 s at 15 nodes/s = 75 intervals after the gate
    start = path.n_nodes - 76
    assert t[-1] - t[start] == pytest.approx(5.0)
    assert t[-1] == pytest.approx(17.0)
    assert_allclose(np.diff(t[start:]), 5.0 / 75, rtol=1e-9)
    assert_allclose(pos[start], TARGET_M + [0.0, 0.0, 2.0], atol=1e-6)
    assert_allclose(pos[-1], TARGET_M, atol=1e-6)
    assert_allclose(vel[start:], np.tile([0.0, 0.0, -0.4], (76, 1)), atol=1e-6)
    assert_allclose(u[start + 1 :], np.tile(-PAPER_GRAVITY_M_S2, (75, 1)), atol=0.0)
    # hover: m_dot = -alpha m g, so m = m_gate exp(-alpha g tau)
    tau = t[start:] - t[start]
    assert_allclose(mass[start:], mass[start] * np.exp(-0.0015 * 9.81 * tau), rtol=1e-12)
    assert path.fuel_kg == pytest.approx(mass[0] - mass[-1])
    assert gate.fuel_kg == path.fuel_kg and gate.t_f_s == path.t_f_s
    assert "straight down at 0.4 m/s from 2 m above the target" in path.message


def plan_with(problem, descent, *, t_f=None):
    from lander_guidance import plan

    return plan(replace(problem, terminal_descent=descent, time_of_flight_s=t_f))


@pytest.mark.parametrize("profile", ["gfoldlander", "paper"])
def test_improved_plan_is_lossless_rate_limited_and_flies_when_resimulated(planner, profile):
    problem = profile_problem(
        profile, max_thrust_tilt_deg=15.0, max_lateral_jerk_m_s3=3.0, thrust_margin=0.1
    )
    problem = replace(problem, terminal_descent=DESCENT).check()
    result = planner.plan(problem)
    assert result.status is GuidanceStatus.OPTIMAL, result.reason
    assert result.lossless_gap < 1e-6  # tight with the cone, the rate limit and the raised rho_1
    path = result.path
    u = path.accel_thrust_m_s2
    assert thrust_tilt_deg(u).max() <= 15.0 + 1e-4
    lateral = u[:, :2]
    rate = np.linalg.norm(np.diff(lateral, axis=0), axis=1) / np.diff(path.t_s)
    assert rate.max() <= 3.0 * (1 + 1e-4)
    assert_allclose(lateral[0], 0.0, atol=1e-7)  # released upright: vertical thrust
    gate = path.n_nodes - 76
    assert_allclose(lateral[gate], 0.0, atol=1e-7)  # straight down from the gate
    force = np.linalg.norm(u, axis=1) * path.mass_kg
    lo, hi = problem.plan_thrust_bounds_n()
    assert force.min() >= lo * (1 - 1e-5) and force.max() <= hi * (1 + 1e-5)
    # the whole path, descent included, flown by an independent integrator of its own thrust
    check = resimulate(path, problem.vehicle.alpha_kg_per_n_s)
    assert check.max_pos_error_m < 0.05
    assert check.final_vel_error_m_s < 0.02
    assert abs(check.final_mass_error_kg) < 0.05


def test_descent_the_thrust_bounds_cannot_hover_is_infeasible_with_the_reason():
    # rho_1 above the weight of the full vehicle after the descent, 2427.6 kg x 9.81 m/s^2 x
    # exp(-0.0015 x 9.81 x 5) = 22.1 kN: it can never descend at constant speed
    high_min = replace(paper_problem().vehicle, thrust_min_n=23000.0)
    result = plan_with(paper_problem(vehicle=high_min), DESCENT)
    assert result.status is GuidanceStatus.INFEASIBLE
    assert result.reason == (
        "terminal_descent: the hover thrust at touchdown, 22125 N, is below the plan's smallest "
        "thrust 23000 N"
    )
    # rho_1 = 21 kN: hovering is possible only while the vehicle weighs more than 2141 kg, which
    # leaves too little propellant for the divert: the search says so, naming the descent
    result = plan_with(paper_problem(vehicle=replace(high_min, thrust_min_n=21000.0)), DESCENT)
    assert result.status is GuidanceStatus.INFEASIBLE
    assert "terminal_descent = 2 m at 0.4 m/s, hovering at the gate" in result.reason


def test_terminal_descent_is_validated_by_name():
    problem = paper_problem(terminal_descent=TerminalDescent(2.0, 0.0))
    assert "terminal_descent.speed_m_s: must be > 0, got 0.0" in problem.validate()
