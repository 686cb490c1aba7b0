"""The simulator's tick grid: which state a control tick acts on, and the rate read from states."""

from __future__ import annotations

import pytest

from lander_core.sim_time import MERGE_NS, expected_state_ns, rate_of_states, tick_time_ns

pytestmark = pytest.mark.pure

HZ = 60


@pytest.mark.parametrize(
    ("offset_ns", "tick"),
    [
        (0, 4),  # at simulator tick 5's own instant: before its step, on tick 4's state
        (-MERGE_NS // 2, 4),  # just before it (merged into tick 5 by the clock)
        (-MERGE_NS * 5, 4),  # a control tick well before tick 5
        (MERGE_NS // 2, 5),  # just after tick 5 was stepped
        (8_000_000, 5),  # halfway to tick 6
    ],
)
def test_a_control_tick_acts_on_the_latest_simulator_tick_strictly_before_it(offset_ns, tick):
    t_ns = tick_time_ns(5, HZ) + offset_ns
    assert expected_state_ns(t_ns, HZ) == tick_time_ns(tick, HZ)


def test_every_tick_of_an_hour_expects_the_state_before_it():
    # the grid's rounding (16666666 / 16666667 ns steps) never makes a tick expect its own state
    for k in range(1, 60 * 3600, 997):
        assert expected_state_ns(tick_time_ns(k, HZ), HZ) == tick_time_ns(k - 1, HZ)
    assert expected_state_ns(0, HZ) == 0  # nothing before the first


def test_the_rate_is_read_from_two_states_on_one_grid():
    t = [tick_time_ns(k, HZ) for k in (100, 101, 104)]
    assert rate_of_states(t[0], 7, t[1], 8) == 60
    assert rate_of_states(t[0], 7, t[2], 11) == 60
    assert rate_of_states(tick_time_ns(3, 120), 3, tick_time_ns(4, 120), 4) == 120
    # off the grid (a state published between ticks, at a reset) or not later: unknown
    assert rate_of_states(t[0] + 5_000, 7, t[1], 8) is None
    assert rate_of_states(t[1], 8, t[0], 7) is None
    assert rate_of_states(t[0], 8, t[1], 8) is None
