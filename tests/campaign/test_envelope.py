"""The envelope distribution: reproducible draws, within their ranges, with the documented
shape; scenario files that read back exactly; a scenario's plant section."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from lander_bringup.envelope import (
    draw,
    envelope_from_dict,
    load_envelope,
    scenario_of,
    scenario_yaml,
)
from lander_core import files
from lander_core.profile import load_profile
from lander_core.scenario import PlantError, load_scenario, scenario_from_dict
from lander_core.validate import ConfigError

pytestmark = pytest.mark.pure


@pytest.fixture(scope="module")
def envelope():
    return load_envelope("envelope")


def _raw(name: str = "envelope") -> dict:
    return yaml.safe_load(files.resolve(name, "envelopes").read_text())


def test_a_draw_depends_on_seed_and_index_only(envelope):
    forward = [draw(envelope, 11, i) for i in range(40)]
    backward = [draw(envelope, 11, i) for i in reversed(range(40))][::-1]
    assert forward == backward
    # the same index out of a longer or shorter campaign, and a draw alone
    assert draw(envelope, 11, 17) == forward[17]
    assert draw(envelope, 12, 17) != forward[17]


def test_switching_a_feature_off_leaves_the_others_unchanged(envelope):
    raw = _raw()
    raw["velocity"]["fraction"] = 0.0
    still = envelope_from_dict(raw)
    for index in range(30):
        a, b = draw(envelope, 5, index), draw(still, 5, index)
        assert b.release_vel_m_s == (0.0, 0.0, 0.0)
        assert (a.release_pos_m, a.wind, a.plant) == (b.release_pos_m, b.wind, b.plant)


def test_draws_stay_in_the_documented_ranges(envelope):
    target = envelope.target_pos_m
    for index in range(300):
        d = draw(envelope, 1, index)
        offset = np.asarray(d.release_pos_m[:2]) - target[:2]
        assert math.isclose(float(np.linalg.norm(offset)), d.divert_m, rel_tol=1e-12)
        assert 0.0 <= d.divert_m <= 120.0
        assert 30.0 <= d.release_pos_m[2] <= 100.0
        vx, vy, vz = d.release_vel_m_s
        assert math.hypot(vx, vy) <= 5.0 + 1e-12 and -5.0 <= vz <= 0.0
        assert d.plant == PlantError()  # the default envelope flies the believed vehicle
        assert d.latency is None


def test_release_points_are_uniform_over_the_disc(envelope):
    """Uniform over the area: P(d <= r) = (r / 120)^2, so E[d^2] = 120^2 / 2 and half the draws
    fall within 120 / sqrt(2) = 84.85 m."""
    n = 4000
    d = np.array([draw(envelope, 2, i).divert_m for i in range(n)])
    # E[d^2] of U(0, R^2) is R^2 / 2 with standard deviation R^2 / sqrt(12 n)
    assert abs(np.mean(d**2) - 7200.0) < 4 * 14400.0 / math.sqrt(12 * n)
    inside = np.mean(d <= 120.0 / math.sqrt(2.0))
    assert abs(inside - 0.5) < 4 * math.sqrt(0.25 / n)


def test_fractions_of_the_optional_features(envelope):
    n = 2000
    draws = [draw(envelope, 3, i) for i in range(n)]
    moving = np.mean([d.release_vel_m_s != (0.0, 0.0, 0.0) for d in draws])
    drawn_wind = np.mean([d.wind_label.startswith("drawn") for d in draws])
    assert abs(moving - 0.5) < 4 * math.sqrt(0.25 / n)
    assert abs(drawn_wind - 0.25) < 4 * math.sqrt(0.25 * 0.75 / n)
    shipped = {d.wind_label for d in draws if not d.wind_label.startswith("drawn")}
    assert shipped == {"wind1", "wind2", "wind3"}


def test_plant_errors_and_latency_when_switched_on():
    raw = _raw()
    raw["plant"]["fraction"] = 1.0
    raw["latency"] = {"fraction": 1.0, "models": ["fixed:1", "fixed:2"]}
    env = envelope_from_dict(raw)
    draws = [draw(env, 4, i) for i in range(200)]
    assert all(0.95 <= d.plant.dry_mass_scale <= 1.05 for d in draws)
    assert all(0.97 <= d.plant.thrust_scale <= 1.03 for d in draws)
    assert {d.latency for d in draws} == {"fixed:1", "fixed:2"}
    # each draw's ages are its own: a latency seed per draw, the same when drawn again
    assert len({d.latency_seed for d in draws}) == len(draws)
    assert [draw(env, 4, i).latency_seed for i in range(3)] == [d.latency_seed for d in draws[:3]]
    header = scenario_yaml(env, draws[0]).splitlines()[3]
    assert header == (
        f"# (this draw is flown with --latency {draws[0].latency} --latency-seed "
        f"{draws[0].latency_seed})"
    )
    with_errors = load_envelope("envelope-errors")  # extends envelope, half with errors
    assert with_errors.base == load_envelope("envelope").base
    share = np.mean([not draw(with_errors, 4, i).plant.nominal for i in range(1000)])
    assert abs(share - 0.5) < 4 * math.sqrt(0.25 / 1000)


def test_the_scenario_file_reads_back_exactly(envelope, tmp_path):
    raw = _raw()
    raw["plant"]["fraction"] = 1.0
    env = envelope_from_dict(raw)
    for index in range(5):
        d = draw(env, 9, index)
        path = tmp_path / f"{d.name}.yaml"
        path.write_text(scenario_yaml(env, d))
        read = load_scenario(path)
        direct = scenario_of(env, d)
        assert read.initial_pos_m.tolist() == list(d.release_pos_m)  # bit for bit
        assert read.initial_vel_m_s.tolist() == list(d.release_vel_m_s)
        assert read.wind.vector_m_s.tolist() == direct.wind.vector_m_s.tolist()
        assert read.plant == d.plant
        assert read.target_pos_m.tolist() == [-40.0, -10.0, -1.18]


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda r: r["release"].update(altitude_m=[100, 30]), r"release\.altitude_m: low 100"),
        (lambda r: r["velocity"].update(fraction=1.5), r"velocity\.fraction: must be <= 1"),
        (lambda r: r["wind"].update(shipped=["wind9"]), r"unknown wind 'wind9'"),
        (lambda r: r.update(colour="red"), r"colour"),
        (lambda r: r["release"].update(horizontal_divert_m=[0, 900]), r"release point"),
        (lambda r: r["latency"].update(fraction=0.5, models=[]), r"latency\.models"),
    ],
)
def test_a_bad_envelope_names_the_field(edit, match):
    raw = _raw()
    edit(raw)
    with pytest.raises(ConfigError, match=match):
        envelope_from_dict(raw)


def test_plant_section_of_a_scenario():
    raw = yaml.safe_load(files.resolve("table2-1", "scenarios").read_text())
    assert scenario_from_dict(raw).plant == PlantError()  # left out: the believed vehicle
    raw["plant"] = {"dry_mass_scale": 1.04, "thrust_scale": 0.98}
    scenario = scenario_from_dict(raw)
    profile = load_profile("gfoldlander")
    plant = scenario.plant.plant_profile(profile)
    assert plant.body.dry_mass_kg == pytest.approx(712.68 * 1.04, rel=1e-12)
    assert plant.propellant == profile.propellant and plant.thrusters == profile.thrusters
    assert PlantError().plant_profile(profile) is profile
    raw["plant"] = {"thrust_scale": 3.0}
    with pytest.raises(ConfigError, match=r"plant\.thrust_scale: must be <= 2"):
        scenario_from_dict(raw)
    raw["plant"] = {"dry_mass": 1.0}
    with pytest.raises(ConfigError, match=r"plant.*dry_mass"):
        scenario_from_dict(raw)
