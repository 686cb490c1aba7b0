"""Injected command age with the offline engine (the lockstep order in one process): exactly
what the model says is flown, a realtime age trace and the model measured from it give the same
flight within the noise of where the late steps fall, and delay compensation holds the flight
together under an age the paper's controller does not settle with."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lander_bringup.offline import fly
from lander_control.config import ControllerConfig
from lander_core.latency import LatencyModel, parse_latency
from lander_core.profile import load_profile
from lander_core.scenario import load_scenario

pytestmark = pytest.mark.sim

TRACE_FILE = Path(__file__).resolve().parents[1] / "data" / "realtime_ages_table2-1.txt"


def _trace() -> list[int]:
    lines = [x for x in TRACE_FILE.read_text().splitlines() if not x.startswith("#")]
    return [int(a) for a in " ".join(lines).split()]


class Replay:
    """A latency model that replays a measured age sequence step by step (then age 0)."""

    def __init__(self, ages: list[int]) -> None:
        self.ages, self.max_age = ages, max(ages)

    def sampler(self, seed: int, episode: int):
        it = iter(self.ages)
        return lambda: next(it, 0)


@pytest.fixture(scope="module")
def table2_1():
    scenario = load_scenario("table2-1")
    return scenario, load_profile(scenario.profile_name())


@pytest.fixture(scope="module")
def undelayed(table2_1):
    return fly(*table2_1, analyse=True)


def test_age_0_is_the_undelayed_flight_and_a_fixed_age_is_flown_exactly(table2_1, undelayed):
    zero = fly(*table2_1, latency=parse_latency("fixed:0"), analyse=True)
    assert zero.result.propellant_used_kg == undelayed.result.propellant_used_kg
    assert zero.report.rmse_position_m == undelayed.report.rmse_position_m
    four = fly(*table2_1, latency=parse_latency("fixed:4"), analyse=True)
    hist = four.report.command_age_histogram
    # no command four ticks old exists on the first four steps: the release command flies
    assert {a: hist[a] for a in range(4)} == {0: 1, 1: 1, 2: 1, 3: 1}
    assert set(hist) == {0, 1, 2, 3, 4} and hist[4] > 600
    assert four.result.propellant_used_kg != undelayed.result.propellant_used_kg


def test_a_realtime_age_trace_and_its_measured_model_fly_alike(table2_1):
    """The small version of flying a lockstep run with the ages of a realtime recording.

    The reference flies, step by step, the ages measured in a realtime episode (90 % at 0, runs
    up to 3 ticks). The model is measured from that flight as ``--latency from:`` measures a
    recording (the chain of its ages, step to step) and flown three times with new draws.
    Tolerances: the draws put the late steps elsewhere in the flight; over six draws of this
    model the position RMSE spread over 0.008 m and the velocity RMSE over 0.001 m/s, and the
    reference sat 0.009 m and 0.001 m/s from their mean. So the mean of three draws must come
    within 0.02 m and 0.005 m/s of the reference, and their ages must have its share at age 0
    within 5 points (the share varied by 3 points between draws). This disturbance is small:
    the undelayed flight is within those RMSE tolerances too (0.012 m, 0.002 m/s away); what
    tells a flight with the model from one without is the share at age 0 (1.0 against 0.9).
    """
    trace = _trace()
    reference = fly(*table2_1, latency=Replay(trace), analyse=True)
    measured = reference.series.command_age_ticks
    measured = [int(a) for a in measured[np.isfinite(measured)]]
    assert measured == trace  # the trace was flown as measured
    model = LatencyModel.from_sequences([measured])
    draws = [fly(*table2_1, latency=model, episode=n, analyse=True) for n in (1, 2, 3)]
    assert all(d.result.landed for d in draws) and reference.result.landed
    r_ref, r_draws = reference.report, [d.report for d in draws]
    assert abs(np.mean([r.rmse_position_m for r in r_draws]) - r_ref.rmse_position_m) < 0.02
    assert abs(np.mean([r.rmse_velocity_m_s for r in r_draws]) - r_ref.rmse_velocity_m_s) < 0.005
    pooled: dict[int, int] = {}
    for r in r_draws:
        for age, n in r.command_age_histogram.items():
            pooled[age] = pooled.get(age, 0) + n
    share_0 = pooled[0] / sum(pooled.values())
    assert abs(share_0 - trace.count(0) / len(trace)) < 0.05
    assert max(pooled) <= max(trace) + 1 and max(pooled) >= 1


def test_delay_compensation_keeps_the_undelayed_velocity_tracking_under_nine_ticks():
    scenario = load_scenario("table2-4")
    profile = load_profile(scenario.profile_name())
    late = parse_latency("fixed:9")
    base = fly(scenario, profile, analyse=True).report
    plain = fly(scenario, profile, latency=late, analyse=True)
    on = ControllerConfig.from_mapping({"delay_compensation": True})
    compensated = fly(scenario, profile, control=on, latency=late, analyse=True)
    assert compensated.result.landed
    excess_plain = plain.report.rmse_velocity_m_s - base.rmse_velocity_m_s
    excess_comp = compensated.report.rmse_velocity_m_s - base.rmse_velocity_m_s
    # measured: 0.158 m/s undelayed, 0.270 without compensation, 0.172 with it
    assert excess_plain > 0.05 and excess_comp < 0.5 * excess_plain
    # with no latency, compensation changes nothing (the expected age is 0)
    assert fly(scenario, profile, control=on, analyse=True).report.rmse_velocity_m_s == (
        base.rmse_velocity_m_s
    )
