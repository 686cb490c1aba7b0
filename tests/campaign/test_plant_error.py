"""A scenario's plant error reaches the simulated vehicle only."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from lander_core import files
from lander_core.profile import load_profile
from lander_core.scenario import scenario_from_dict

pytestmark = pytest.mark.sim


def test_the_plant_delivers_and_burns_for_its_thrust_scale():
    """The same command for one tick: the plant with thrust_scale 1.1 burns 1.1 times the
    propellant and gains 1.1 times the thrust's share of the vertical speed."""
    from lander_sim.plant import plant_for_scenario

    raw = yaml.safe_load(files.resolve("table2-1", "scenarios").read_text())
    profile = load_profile("gfoldlander")
    burned, dv = [], []
    for scale in (1.0, 1.1):
        raw["plant"] = {"thrust_scale": scale}
        scenario = scenario_from_dict(raw)
        with plant_for_scenario(profile, scenario) as plant:
            state = plant.reset(scenario.initial_pos_m, scenario.initial_vel_m_s,
                                scenario.target_pos_m)  # fmt: skip
            before = plant.propellant_kg
            plant.apply_command(np.zeros(4), np.full(4, 4000.0))
            after = plant.step()
            burned.append(before - plant.propellant_kg)
            g_dt = 9.80665 * (after.t_s - state.t_s)
            dv.append(after.vel_world_m_s[2] - state.vel_world_m_s[2] + g_dt)
    assert burned[1] / burned[0] == pytest.approx(1.1, rel=1e-9)
    assert dv[1] / dv[0] == pytest.approx(1.1, rel=2e-3)
