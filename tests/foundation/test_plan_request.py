"""problem_to_request / request_to_problem: the plan request carries the problem without loss,
and what a request leaves at zero is filled by the same rule as a scenario file."""

from __future__ import annotations

from dataclasses import fields

import numpy as np
import pytest

from lander_core.problem import (
    PAPER_GRAVITY_M_S2,
    Discretisation,
    GuidanceProblem,
    PathConstraints,
    TerminalDescent,
    Vehicle,
)
from lander_core.profile import load_profile
from lander_core.scenario import load_scenario
from lander_core.validate import ConfigError

convert = pytest.importorskip("lander_msgs_py.convert", reason="lander_msgs not built")

pytestmark = pytest.mark.pure


def _assert_same(a: GuidanceProblem, b: GuidanceProblem) -> None:
    for f in fields(GuidanceProblem):
        if f.name == "name":
            continue
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y, err_msg=f.name)
        else:
            assert x == y, f.name


def _explicit_problem() -> GuidanceProblem:
    return GuidanceProblem(
        gravity_m_s2=np.array([0.0, 0.0, -3.71]),
        vehicle=Vehicle(900.0, 2000.0, 5000.0, 20000.0, 0.002),
        initial_pos_m=np.array([12.5, -7.25, 80.0]),
        initial_vel_m_s=np.array([1.0, -0.5, -3.0]),
        target_pos_m=np.array([0.0, 0.0, -1.0]),
        target_vel_m_s=np.array([0.0, 0.0, -0.25]),
        constraints=PathConstraints(
            max_propellant_fraction=0.6,
            glide_slope_deg=5.0,
            max_speed_m_s=40.0,
            max_descent_speed_m_s=20.0,
            max_vertical_accel_m_s2=12.0,
            max_thrust_tilt_deg=35.0,
            max_lateral_jerk_m_s3=2.5,
            thrust_margin=0.15,
        ),
        discretisation=Discretisation(nodes_per_second=12.0),
        time_of_flight_s=17.5,
        terminal_descent=TerminalDescent(gate_height_m=3.0, speed_m_s=0.35),
    )


def test_an_explicit_problem_round_trips_exactly():
    problem = _explicit_problem()
    req = convert.problem_to_request(problem)
    assert req.profile == ""
    assert (req.max_thrust_tilt_deg, req.glide_slope_deg, req.time_of_flight_s) == (35.0, 5.0, 17.5)
    assert (req.max_lateral_jerk_m_s3, req.thrust_margin) == (2.5, 0.15)
    assert (req.terminal_gate_height_m, req.terminal_descent_speed_m_s) == (3.0, 0.35)
    _assert_same(convert.request_to_problem(req), problem)


def test_the_improved_gncs_options_travel_with_the_profile():
    from lander_control.gnc import load_gnc

    gfold = load_profile("gfoldlander")
    gnc = load_gnc("improved")
    config = gnc.controller_config(gfold.name)
    problem = gnc.apply(load_scenario("table2-1"), config).guidance_problem(gfold)
    back = convert.request_to_problem(convert.problem_to_request(problem, profile="gfoldlander"))
    _assert_same(back, problem)
    assert back.constraints.max_thrust_tilt_deg == config.attitude_max_tilt_deg
    assert back.terminal_descent is not None and back.constraints.thrust_margin is not None
    assert back.vehicle.balanced_thrust_max_n == pytest.approx(4 * gfold.thrusters.clip.max_n)


def test_no_gate_height_is_no_terminal_descent():
    req = convert.problem_to_request(_explicit_problem())
    req.terminal_gate_height_m = 0.0
    assert convert.request_to_problem(req).terminal_descent is None
    req.terminal_gate_height_m, req.terminal_descent_speed_m_s = 2.0, 0.0
    errors = convert.request_to_problem(req).validate()
    assert "terminal_descent.speed_m_s: must be > 0, got 0.0" in errors


def test_the_control_nodes_request_gives_the_guidance_the_scenarios_problem():
    """The graph's path: scenario + profile -> request (named profile) -> the same problem."""
    gfold = load_profile("gfoldlander")
    problem = load_scenario("table2-6").guidance_problem(gfold)
    req = convert.problem_to_request(problem, profile="gfoldlander")
    assert req.profile == "gfoldlander"
    back = convert.request_to_problem(req)
    _assert_same(back, problem)
    # the Table 2 scenarios fly the paper's time of flight (their paper.t_f_guidance_s)
    assert back.constraints.max_thrust_tilt_deg is None and back.time_of_flight_s == 14.0
    searched = load_scenario("table2-6").with_time_of_flight("searched").guidance_problem(gfold)
    req = convert.problem_to_request(searched, profile="gfoldlander")
    assert convert.request_to_problem(req).time_of_flight_s is None


def test_zeros_are_filled_from_the_profile_else_the_paper():
    paper = load_profile("paper")
    req = convert.problem_to_request(_explicit_problem(), profile="paper")
    req.gravity.z = 0.0
    req.max_propellant_fraction = 0.0
    req.nodes_per_second = 0.0
    req.time_of_flight_s = 0.0
    req.max_speed_m_s = -1.0  # negative: off, like zero
    p = convert.request_to_problem(req)
    assert p.vehicle == Vehicle.from_profile(paper)  # the numbers are not used with a profile
    np.testing.assert_array_equal(p.gravity_m_s2, paper.gravity_m_s2)
    assert p.constraints.max_propellant_fraction == paper.guidance.max_propellant_fraction
    assert p.constraints.max_speed_m_s is None and p.time_of_flight_s is None
    assert p.discretisation == Discretisation()
    req.profile = ""
    p = convert.request_to_problem(req)
    np.testing.assert_array_equal(p.gravity_m_s2, PAPER_GRAVITY_M_S2)
    assert p.vehicle == _explicit_problem().vehicle


def test_nan_is_kept_for_the_planner_to_name():
    req = convert.problem_to_request(_explicit_problem())
    req.max_speed_m_s = float("nan")
    errors = convert.request_to_problem(req).validate()
    assert any(e.startswith("constraints.max_speed_m_s") for e in errors), errors


def test_a_node_count_cannot_travel_and_an_unknown_profile_is_named():
    problem = _explicit_problem()
    fixed = GuidanceProblem(**{
        **{f.name: getattr(problem, f.name) for f in fields(GuidanceProblem)},
        "discretisation": Discretisation(n_nodes=200),
    })  # fmt: skip
    with pytest.raises(ConfigError, match=r"discretisation\.n_nodes"):
        convert.problem_to_request(fixed)
    req = convert.problem_to_request(problem, profile="no-such-profile")
    with pytest.raises(ConfigError, match="unknown profile 'no-such-profile'"):
        convert.request_to_problem(req)


def test_the_run_token_travels_in_the_request_and_nowhere_else():
    problem = _explicit_problem()
    req = convert.problem_to_request(problem, run_token="abc123")
    assert req.run_token == "abc123"
    assert convert.problem_to_request(problem).run_token == ""
    _assert_same(convert.request_to_problem(req), problem)  # not part of the problem
