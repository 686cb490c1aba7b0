"""GNC selections: the shipped files, the layering of controller parameters, the guidance
options a selection puts on a scenario, and bad files named by key."""

from __future__ import annotations

import pytest
import yaml

from lander_control.config import (
    AllocationMethod,
    AttitudeReferenceMode,
    ControllerConfig,
    ReferenceMode,
)
from lander_control.gnc import ATTITUDE_LIMIT, DEFAULT_GNC, available_gnc, gnc_from_dict, load_gnc
from lander_core import files
from lander_core.problem import TerminalDescent
from lander_core.scenario import load_scenario
from lander_core.validate import ConfigError

pytestmark = pytest.mark.pure


def test_the_papers_gnc_is_the_default_and_sets_nothing():
    assert DEFAULT_GNC == "paper" == files.node_parameters("common")["gnc"]
    assert {"paper", "improved"} <= set(available_gnc())
    paper = load_gnc("paper")
    assert paper.controller_config("gfoldlander") == ControllerConfig()
    scenario = load_scenario("table2-3")
    applied = paper.apply(scenario, ControllerConfig())
    assert applied.constraints == scenario.constraints
    assert applied.terminal_descent is None


def test_improved_reads_as_one_coherent_set():
    improved = load_gnc("improved")
    config = improved.controller_config("gfoldlander")
    assert config.attitude_reference is AttitudeReferenceMode.THRUST
    assert config.reference_mode is ReferenceMode.TIME
    assert config.allocation_method is AllocationMethod.MIQP
    scenario = improved.apply(load_scenario("table2-6"), config)
    c = scenario.constraints
    # the plan's pointing cone is the controller's tilt limit: one number, one home
    assert improved.constraints["max_thrust_tilt_deg"] == ATTITUDE_LIMIT
    assert c.max_thrust_tilt_deg == config.attitude_max_tilt_deg
    assert c.thrust_margin is not None and c.max_lateral_jerk_m_s3 is not None
    assert isinstance(scenario.terminal_descent, TerminalDescent)
    # what the GNC does not set stays the scenario's
    assert (
        c.max_propellant_fraction == load_scenario("table2-6").constraints.max_propellant_fraction
    )
    assert scenario.episode.max_tilt_deg == load_scenario("table2-6").episode.max_tilt_deg
    assert scenario.episode.max_touchdown_speed_m_s is None  # the judge is the scenario's


def test_flown_is_the_scenario_on_its_own_profile_with_the_gncs_options():
    improved = load_gnc("improved")
    scenario, profile, config = improved.flown("table2-4", {"kp_position": 2.5})
    assert profile.name == load_scenario("table2-4").profile_name(None)
    assert config == improved.controller_config(profile.name, {"kp_position": 2.5})
    applied = improved.apply(load_scenario("table2-4"), config)
    assert scenario.constraints == applied.constraints != load_scenario("table2-4").constraints
    assert scenario.terminal_descent == applied.terminal_descent is not None
    assert scenario.time_of_flight_s == applied.time_of_flight_s
    # a scenario value is taken as it is
    given = load_scenario("table2-4")
    assert improved.flown(given)[0].constraints == applied.constraints


def test_layers_file_then_gnc_then_profile_then_explicit():
    data = {
        "name": "layered",
        "control": {"kp_position": 4, "miqp_fuel_weight": 0.001, "attitude_max_tilt_deg": 12},
        "guidance": {"constraints": {"max_thrust_tilt_deg": ATTITUDE_LIMIT}},
        "profiles": {"paper": {"control": {"miqp_fuel_weight": 0.01}}},
    }
    gnc = gnc_from_dict(data)
    shipped = files.node_parameters("control")
    assert gnc.controller_config("gfoldlander").kd_position == shipped["kd_position"]
    assert gnc.controller_config("gfoldlander").miqp_fuel_weight == 0.001
    assert gnc.controller_config("paper").miqp_fuel_weight == 0.01
    explicit = gnc.controller_config("paper", {"miqp_fuel_weight": 0.1, "kp_position": 2.0})
    assert (explicit.miqp_fuel_weight, explicit.kp_position) == (0.1, 2.0)
    # a whole number for a real parameter stays real, so a ROS parameter keeps its type
    values = gnc.control_parameters("gfoldlander")
    assert isinstance(values["kp_position"], float) and values["kp_position"] == 4.0
    # the explicit tilt limit moves the plan's cone with it
    tilted = gnc.controller_config("gfoldlander", {"attitude_max_tilt_deg": 20.0})
    assert gnc.guidance_constraints(tilted) == {"max_thrust_tilt_deg": 20.0}


def test_a_copy_is_a_variant(tmp_path):
    data = yaml.safe_load(files.resolve("improved", "gnc").read_text())
    data["name"] = "gentler"
    data["guidance"]["terminal_descent"] = None  # a null removes the scenario's descent too
    data["control"]["attitude_max_tilt_deg"] = 10.0
    path = tmp_path / "gentler.yaml"
    path.write_text(yaml.safe_dump(data))
    gnc = load_gnc(path)
    config = gnc.controller_config("gfoldlander")
    scenario = gnc.apply(load_scenario("table2-1"), config)
    assert gnc.name == "gentler" and scenario.terminal_descent is None
    assert scenario.constraints.max_thrust_tilt_deg == 10.0


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"contrl": {}}, r"gnc 'bad': unknown key\(s\) contrl"),
        ({"control": {"kp_positon": 3.0}}, r"gnc 'bad'\.control: unknown key\(s\) kp_positon"),
        ({"control": {"kp_position": -3.0}}, r"control\.kp_position: must be > 0"),
        ({"guidance": {"constraints": {"max_propellant_fraction": 0.5}}}, r"unknown key"),
        ({"guidance": {"constraints": {"thrust_margin": 0.7}}}, r"thrust_margin: must be in"),
        ({"guidance": {"constraints": {"glide_slope_deg": "steep"}}}, r"must be a number"),
        ({"guidance": {"terminal_descent": {"gate_height_m": 2.0}}}, r"speed_m_s: missing"),
        (
            {"guidance": {"terminal_descent": {"gate_height_m": -1.0, "speed_m_s": 0.4}}},
            r"guidance\.terminal_descent\.gate_height_m: must be > 0",
        ),
        ({"profiles": {"paper": {"contrl": {}}}}, r"profiles\.paper: unknown key\(s\) contrl"),
        ({"profiles": {"paper": {"control": {"rate_hz": 0}}}}, r"control\.rate_hz: must be > 0"),
    ],
)
def test_bad_files_are_named(data, message):
    with pytest.raises(ConfigError, match=message):
        gnc_from_dict({"name": "bad", **data})


def test_an_unknown_gnc_lists_the_known_ones():
    with pytest.raises(ConfigError, match=r"unknown gnc 'better'; known: .*improved.*paper"):
        load_gnc("better")
