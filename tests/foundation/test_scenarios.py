"""The one scenario parser: every section typed and checked, a typo named, the fill-in rule."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml

from lander_core import files
from lander_core.problem import (
    PAPER_GRAVITY_M_S2,
    PAPER_MAX_PROPELLANT_FRACTION,
    PAPER_NODES_PER_SECOND,
    Discretisation,
    PathConstraints,
    ProblemError,
    TerminalDescent,
    Vehicle,
)
from lander_core.profile import DEFAULT_PROFILE, load_profile
from lander_core.scenario import (
    DEFAULT_SCENARIO,
    PaperFigures,
    load_scenario,
    scenario_from_dict,
)
from lander_core.types import RunMode
from lander_core.validate import ConfigError

pytestmark = pytest.mark.pure


def _table2_1() -> dict:
    return yaml.safe_load(files.resolve("table2-1", "scenarios").read_text())


def _problem_2_1() -> dict:
    return yaml.safe_load((files.CONFIG_DIR / "problems" / "table2-1.yaml").read_text())


def _with(data: dict, path: tuple[str, ...], value) -> dict:
    out = copy.deepcopy(data)
    node = out
    for key in path[:-1]:
        node = node.setdefault(key, {})
    node[path[-1]] = value
    return out


@pytest.mark.parametrize(
    ("path", "typo"),
    [
        (("episode",), "timout_s"),
        (("episode",), "max_tilt_degx"),
        (("episode",), "bounds_mx"),
        (("episode", "bounds_m"), "mid"),
        (("paper",), "rmse_positon_m"),
        (("target",), "positon_m"),
        (("initial",), "velocity_ms"),
        (("constraints",), "glide_slop_deg"),
        (("discretisation",), "nodes_per_sec"),
        (("terminal_descent",), "gate_m"),
        (("wind", "velocity"), "vector"),
        (("wind", "density"), "value"),
        ((), "episodes"),
    ],
)
def test_a_typo_in_any_section_is_named(path, typo):
    data = _table2_1()
    if path and path[0] == "wind":
        data["wind"] = yaml.safe_load(files.resolve("wind2", "winds").read_text())
    data = _with(data, (*path, typo), 1.0)
    where = r"\.".join(path)
    with pytest.raises(ConfigError, match=rf"{where}: unknown key\(s\) {typo}\b"):
        scenario_from_dict(data)


def test_a_typo_inside_target_names_the_unknown_key_not_a_missing_one():
    data = _table2_1()
    data["target"] = {"positon_m": [-40.0, -10.0, -1.18]}
    with pytest.raises(ConfigError, match=r"target: unknown key\(s\) positon_m") as exc:
        scenario_from_dict(data)
    assert "missing" not in str(exc.value)


def test_every_section_is_typed():
    s = load_scenario("table2-1")
    assert s.constraints == PathConstraints(max_propellant_fraction=0.7)
    assert s.discretisation == Discretisation(nodes_per_second=15.0)
    assert s.time_of_flight_s == 13.0  # "paper": the paper section's t_f_guidance_s
    assert (s.episode.timeout_s, s.episode.settle_window_s, s.episode.max_tilt_deg) == (
        60.0,
        5.0,
        15.0,
    )
    np.testing.assert_allclose(s.episode.bounds_min_m, [-400.0, -400.0, -20.0])
    assert isinstance(s.paper, PaperFigures)
    assert (s.paper.t_f_guidance_s, s.paper.rmse_mass_kg, s.paper.pr_q_sched) == (
        13.0,
        139.36,
        0.43,
    )
    assert s.paper.as_dict()["t_f_measured_s"] == 12.34 and len(s.paper.as_dict()) == 12
    assert s.vehicle is None and s.profile is None and s.gravity_m_s2 is None


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        (("constraints", "max_thrust_tilt_deg"), 120, r"constraints\.max_thrust_tilt_deg: must be"),
        (("constraints", "glide_slope_deg"), 95.0, r"constraints\.glide_slope_deg: must be"),
        (("constraints", "max_speed_m_s"), 0.0, r"constraints\.max_speed_m_s: must be > 0"),
        (("constraints", "max_propellant_fraction"), 1.5, r"max_propellant_fraction: must be in"),
        (("discretisation", "n_nodes"), 2, r"n_nodes: must be an integer in \[3, 1"),
        (("discretisation", "n_nodes"), 20.5, r"discretisation\.n_nodes: must be an integer"),
        (("discretisation", "nodes_per_second"), 0, r"nodes_per_second: must be in \(0, 100\]"),
        (("time_of_flight_s",), -3.0, r"time_of_flight_s: must be in \(0, 600\] or null"),
        (("paper", "rmse_position_m"), "small", r"paper\.rmse_position_m: must be a number"),
        (("episode", "max_tilt_deg"), 95.0, r"episode\.max_tilt_deg: must be <= 90"),
        (("episode", "max_touchdown_speed_m_s"), 0.0, r"max_touchdown_speed_m_s: must be > 0"),
        (
            ("constraints", "thrust_margin"),
            0.6,
            r"constraints\.thrust_margin: must be in \[0, 0.5\)",
        ),
        (("constraints", "max_lateral_jerk_m_s3"), -1.0, r"max_lateral_jerk_m_s3: must be > 0"),
        (
            ("terminal_descent",),
            {"gate_height_m": 2.0, "speed_m_s": 0.0},
            r"terminal_descent\.speed_m_s: must be > 0",
        ),
        (("terminal_descent",), {"speed_m_s": 0.4}, r"terminal_descent\.gate_height_m: missing"),
    ],
)
def test_bad_values_are_named(path, value, message):
    with pytest.raises(ConfigError, match=message):
        scenario_from_dict(_with(_table2_1(), path, value))


def test_flight_options_are_read_and_reach_the_problem():
    data = _with(_table2_1(), ("terminal_descent",), {"gate_height_m": 3.0, "speed_m_s": 0.5})
    data = _with(data, ("constraints", "thrust_margin"), 0.1)
    data = _with(data, ("constraints", "max_lateral_jerk_m_s3"), 3.0)
    data = _with(data, ("episode", "max_touchdown_speed_m_s"), 0.5)
    s = scenario_from_dict(data)
    assert s.terminal_descent == TerminalDescent(3.0, 0.5)
    assert s.episode.max_touchdown_speed_m_s == 0.5
    problem = s.guidance_problem(load_profile("gfoldlander")).check()
    assert problem.terminal_descent == TerminalDescent(3.0, 0.5)
    assert problem.constraints.thrust_margin == 0.1
    assert problem.constraints.max_lateral_jerk_m_s3 == 3.0
    # the shipped Table 2 sets have none of them: Table 2 stays comparable
    for i in range(1, 7):
        shipped = load_scenario(f"table2-{i}")
        assert shipped.terminal_descent is None
        assert shipped.episode.max_touchdown_speed_m_s is None
        assert shipped.constraints.thrust_margin is None


def test_problem_file_is_a_scenario_with_its_own_vehicle():
    s = load_scenario(files.CONFIG_DIR / "problems" / "table2-1.yaml")
    assert s.vehicle == Vehicle(728.28, 2427.6, 7282.8, 24276.0, 0.0015)
    np.testing.assert_allclose(s.gravity_m_s2, [0.0, 0.0, -9.81])
    problem = s.guidance_problem(None).check()
    assert problem.vehicle == s.vehicle
    with pytest.raises(ConfigError, match=r"\.vehicle: .* can be planned for but not flown"):
        s.profile_name()
    with pytest.raises(ConfigError, match="vehicle: given twice"):
        s.guidance_problem(load_profile("paper"))


def test_vehicle_and_profile_together_are_refused():
    data = _problem_2_1()
    data["profile"] = "paper"
    with pytest.raises(ConfigError, match="either vehicle .* or profile"):
        scenario_from_dict(data)


def test_an_inline_vehicle_is_checked_by_the_problem_rules():
    data = _with(_problem_2_1(), ("vehicle", "thrust_min_n"), 30000.0)
    with pytest.raises(ConfigError, match=r"vehicle\.thrust_min_n: must be < thrust_max_n"):
        scenario_from_dict(data)
    data = _with(_problem_2_1(), ("vehicle", "dry_mas_kg"), 1.0)
    with pytest.raises(ConfigError, match=r"vehicle: unknown key\(s\) dry_mas_kg"):
        scenario_from_dict(data)


def test_left_out_values_come_from_the_profile_else_the_paper():
    data = _table2_1()
    del data["constraints"]["max_propellant_fraction"]
    del data["discretisation"]
    s = scenario_from_dict(data)
    assert s.constraints.max_propellant_fraction is None  # the profile's, when the problem is built
    gfold = load_profile("gfoldlander")
    p = s.guidance_problem(gfold)
    assert p.constraints.max_propellant_fraction == gfold.guidance.max_propellant_fraction
    np.testing.assert_array_equal(p.gravity_m_s2, gfold.gravity_m_s2)  # 9.80665, not 9.81
    assert p.vehicle == Vehicle.from_profile(gfold)
    assert p.vehicle.wet_mass_kg == pytest.approx(2375.6)
    assert p.discretisation.nodes_per_second == PAPER_NODES_PER_SECOND == 15.0
    # a problem file with neither gravity nor lambda: the paper's values
    bare = _problem_2_1()
    del bare["gravity_m_s2"]
    del bare["constraints"]["max_propellant_fraction"]
    q = scenario_from_dict(bare).guidance_problem(None)
    np.testing.assert_array_equal(q.gravity_m_s2, PAPER_GRAVITY_M_S2)
    assert q.constraints.max_propellant_fraction == PAPER_MAX_PROPELLANT_FRACTION == 0.7


def test_the_released_state_replaces_the_initial_one():
    s = load_scenario("table2-4")
    p = s.guidance_problem(load_profile("paper"), initial_pos_m=np.array([1.0, 2.0, 30.0]))
    np.testing.assert_array_equal(p.initial_pos_m, [1.0, 2.0, 30.0])
    np.testing.assert_array_equal(p.initial_vel_m_s, s.initial_vel_m_s)
    np.testing.assert_array_equal(p.target_pos_m, s.target_pos_m)
    assert p.name == "table2-4"


def test_profile_choice_override_then_file_then_default():
    s = load_scenario("table2-1")
    assert s.profile_name() == DEFAULT_PROFILE == "gfoldlander"
    assert s.profile_name("paper") == "paper"
    named = scenario_from_dict({**_table2_1(), "profile": "paper"})
    assert named.profile_name() == "paper"
    assert named.profile_name("gfoldlander") == "gfoldlander"
    assert load_scenario(DEFAULT_SCENARIO).name == "table2-6"


def test_problem_error_is_the_config_error():
    assert ProblemError is ConfigError
    with pytest.raises(ConfigError, match=r"vehicle\.alpha_kg_per_n_s"):
        scenario_from_dict(_with(_problem_2_1(), ("vehicle", "alpha_kg_per_n_s"), 0.0))


def test_run_mode_names_and_parse():
    assert RunMode.names() == ("realtime", "fast", "lockstep")
    assert RunMode.parse("lockstep", "sim.mode") is RunMode.LOCKSTEP
    with pytest.raises(ConfigError, match=r"sim\.mode: must be one of realtime, fast, lockstep"):
        RunMode.parse("turbo", "sim.mode")


@pytest.mark.parametrize("name", [f"table2-{i}" for i in range(1, 7)])
def test_the_table2_scenarios_fly_the_paper_s_time_of_flight_unless_searched(name):
    s = load_scenario(name)
    assert s.time_of_flight_s == s.paper.t_f_guidance_s == (13.0 if int(name[-1]) % 2 else 14.0)
    assert s.with_time_of_flight("searched").time_of_flight_s is None
    assert s.with_time_of_flight("paper").time_of_flight_s == s.paper.t_f_guidance_s
    assert s.with_time_of_flight("scenario") is s


def test_a_paper_time_of_flight_needs_the_paper_figure():
    data = _table2_1()
    data["time_of_flight_s"] = "paper"
    del data["paper"]["t_f_guidance_s"]
    with pytest.raises(ConfigError, match=r"time_of_flight_s: 'paper' needs paper\.t_f_guidance_s"):
        scenario_from_dict(data)
    data = _table2_1()
    data["time_of_flight_s"] = 12.5
    s = scenario_from_dict(data)
    assert s.time_of_flight_s == 12.5
    with pytest.raises(ConfigError, match="time_of_flight: must be one of scenario, searched"):
        s.with_time_of_flight("fastest")
    data["time_of_flight_s"] = "soon"
    with pytest.raises(ConfigError, match="time_of_flight_s: must be"):
        scenario_from_dict(data)
