"""The offline runner with each GNC: the paper's is the controller's defaults exactly, and the
improved one meets its targets on an input set (deterministic, lockstep order)."""

from __future__ import annotations

import json

import pytest

from lander_bringup import offline
from lander_control.config import ControllerConfig
from lander_control.gnc import load_gnc
from lander_core.profile import load_profile
from lander_core.scenario import load_scenario

pytestmark = pytest.mark.sim


def test_the_papers_gnc_flies_exactly_the_defaults(capsys):
    assert offline.main(["--scenario", "table2-1", "--json"]) == 0
    default = json.loads(capsys.readouterr().out)
    assert offline.main(["--scenario", "table2-1", "--gnc", "paper", "--json"]) == 0
    paper = json.loads(capsys.readouterr().out)
    episode = offline.fly(
        load_scenario("table2-1"), load_profile("gfoldlander"), control=ControllerConfig(),
        analyse=True,
    )  # fmt: skip
    direct = episode.summary()
    for key in ("fuel_used_kg", "touchdown_speed_m_s", "rmse_position_m", "residual_q_mean_n"):
        assert default[key] == paper[key] == direct[key], key
    assert default["gnc"] == paper["gnc"] == "paper"


def test_the_improved_gnc_meets_its_targets_on_input_set_5():
    gnc = load_gnc("improved")
    profile = load_profile("gfoldlander")
    config = gnc.controller_config(profile.name)
    episode = offline.fly(
        gnc.apply(load_scenario("table2-5"), config), profile, control=config, analyse=True
    )
    s = episode.summary()
    assert s["landed"], s["reason"]
    assert s["touchdown_speed_m_s"] <= 0.5
    assert s["touchdown_vertical_speed_m_s"] == pytest.approx(
        gnc.terminal_descent.speed_m_s, abs=0.02
    )
    assert s["touchdown_horizontal_speed_m_s"] < 0.05
    assert s["touchdown_tilt_deg"] <= 3.0
    # it re-plans in flight: it tracks the path in force, which drifts from the first plan
    assert s["replans"] > 0
    assert s["rmse_position_m_in_force"] <= 0.2 and s["rmse_velocity_m_s_in_force"] <= 0.4
    assert s["rmse_mass_kg"] <= 20.0
    assert s["fuel_used_over_planned"] == pytest.approx(1.0, abs=0.05)
    assert episode.guidance.lossless_gap < 1e-6
