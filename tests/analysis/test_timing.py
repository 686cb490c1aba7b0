"""Command age, deadline misses and lateness: by hand, and on a synthetic recording built to
have them (``synthetic_run``: age 1 on every tick, 2 on each repeated tick, one dropped control
tick after each repeat, episode 2 logged 2 % slower than it was simulated)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from synthetic_run import LOG_STRETCH, N_FLIGHT, RATE_HZ, REPEAT_EVERY, T_F_S, write_synthetic_run

from lander_analysis import timing
from lander_analysis.report import analyse_recording
from lander_core.types import RunMode

pytestmark = pytest.mark.pure


def test_command_age_is_the_step_tick_minus_the_state_tick_of_the_command_flown():
    # commands 1..4 computed from states 0, 1, 1, 3; steps 0..5 fly commands 1, 1, 2, 3, 0, 9
    cmd_tick, cmd_state = np.array([1, 2, 3, 4]), np.array([0, 1, 1, 3])
    steps, flown = np.arange(6), np.array([1, 1, 2, 3, 0, 9])
    ages = timing.command_ages(steps, flown, cmd_tick, cmd_state)
    # step 4 flew no command (stale), step 5 one that was not recorded: no age for either
    np.testing.assert_array_equal(ages[:4], [0, 1, 1, 2])
    assert np.isnan(ages[4:]).all()
    # the commands may come in any order
    shuffled = timing.command_ages(steps, flown, cmd_tick[::-1], cmd_state[::-1])
    np.testing.assert_array_equal(shuffled[:4], [0, 1, 1, 2])
    assert timing.command_ages(steps, flown, np.array([]), np.array([])).shape == (6,)


def test_age_quantiles_are_tick_counts_reached_by_the_share_of_steps():
    tick_s = 1.0 / 60.0
    # 94 steps of age 0, 5 of age 1, 1 of age 7: 94 % at 0, so p95 is 1; p50 0, max 7
    ages = np.array([0] * 94 + [1] * 5 + [7] + [np.nan] * 3, dtype=float)
    f = timing.age_figures(ages, tick_s)
    assert (f.n_steps, f.p50_ticks, f.p95_ticks, f.max_ticks) == (100, 0.0, 1.0, 7.0)
    assert f.histogram == {0: 94, 1: 5, 7: 1}
    assert f.p95_ms == pytest.approx(1000.0 / 60.0) and f.max_ms == pytest.approx(7000.0 / 60.0)
    assert f.share(0) == pytest.approx(0.94) and f.share(1) == pytest.approx(0.99)
    # with 95 of 100 steps at 0 (one step of age 1 less) the 95 % are reached at age 0
    assert timing.age_figures(np.r_[[0.0] * 95, [1.0] * 4, 7.0], tick_s).p95_ticks == 0.0
    empty = timing.age_figures(np.array([np.nan]), tick_s)
    assert empty.n_steps == 0 and math.isnan(empty.p50_ticks) and math.isnan(empty.share(1))


def test_histograms_merge_and_give_back_their_figures():
    merged = timing.merge_histograms([{0: 10, 1: 2}, {"1": 3, "4": 1}, None])
    assert merged == {0: 10, 1: 5, 4: 1}
    f = timing.figures_of_histogram(merged, 0.02)
    assert (f.n_steps, f.p50_ticks, f.max_ticks) == (16, 0.0, 4.0)
    assert f.histogram == merged


def test_tick_period_deadline_misses_and_mode_from_series():
    assert timing.tick_period_s(np.array([1, 2, 4]), np.array([0.1, 0.2, 0.4])) == pytest.approx(
        0.1
    )
    assert math.isnan(timing.tick_period_s(np.array([3]), np.array([0.3])))
    event = np.array([0, 0, 1, 0, 0, 0])  # one STATE report among TIMER reports
    skipped = np.array([5, 1, 9, 2, 0, 3])
    command_tick = np.array([0, 1, 1, 2, 3, 4])  # the first is before any command
    state_tick = np.array([0, 1, 1, 2, 3, 9])
    assert timing.deadline_misses(event, skipped, command_tick, state_tick, None) == 6
    assert timing.deadline_misses(event, skipped, command_tick, state_tick, 3) == 3
    assert timing.recorded_mode(["", "fast", "fast", "realtime"]) is RunMode.FAST
    assert timing.recorded_mode([]) is None and timing.recorded_mode(["warp"]) is None


@pytest.fixture(scope="module")
def reports(tmp_path_factory):
    path = write_synthetic_run(tmp_path_factory.mktemp("timing") / "synthetic.mcap")
    return {r.episode: r for r in analyse_recording(path)}


def test_synthetic_recording_gives_its_command_ages_misses_and_lateness(reports):
    repeats = N_FLIGHT // REPEAT_EVERY  # repeated ticks 30, 60, ..., 360 within the flight
    for number, r in reports.items():
        assert r.command_age_histogram == {1: N_FLIGHT - repeats, 2: repeats}
        assert (r.command_age_p50_ticks, r.command_age_p95_ticks) == (1.0, 1.0)
        assert r.command_age_max_ticks == 2.0
        assert r.command_age_max_ms == pytest.approx(2000.0 / RATE_HZ)
        assert r.deadline_misses == repeats  # one dropped tick after each repeat
        assert r.mode == "realtime" and r.stale_ticks == 0
        stretch = LOG_STRETCH[number]
        assert r.effective_rate == pytest.approx(1.0 / stretch, rel=1e-6)
        # the flight's states span T_F_S of simulated time and stretch times that of wall time
        assert r.sim_lateness_s == pytest.approx((stretch - 1.0) * T_F_S, abs=1e-6)
    d = reports[2].to_dict(json_safe=True)
    assert d["command_age_histogram"] == {1: N_FLIGHT - repeats, 2: repeats}
    assert d["clock_deadline_misses"] == 0  # realtime: the simulator's fast clock never waited


def test_a_recording_without_timing_reports_still_gives_ages_but_no_misses(tmp_path):
    path = write_synthetic_run(tmp_path / "old.mcap", timing=False)
    (r, _) = analyse_recording(path)
    assert r.command_age_max_ticks == 2.0 and r.deadline_misses is None
    assert r.mode == "" and math.isnan(r.sim_lateness_s)  # the mode is not known
    assert r.effective_rate == pytest.approx(1.0, rel=1e-6)
    assert "no controller timing reports recorded: deadline misses unknown" in r.notes
