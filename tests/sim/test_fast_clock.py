"""The fast-mode clock's decisions, driven by scripted controller reports and wall times."""

from __future__ import annotations

import pytest

from lander_sim.fast_clock import (
    CATCH_UP_S,
    IDLE_TIME_FACTOR,
    MERGE_NS,
    Action,
    ControllerReport,
    FastClock,
    SimSide,
    Wait,
    tick_time_ns,
)

pytestmark = pytest.mark.sim

HZ = 60
TICK_NS = tick_time_ns(1, HZ)
DEADLINE_S, SERVICE_S = 1.0, 5.0


def clock(time_factor: float = 1000.0, **kwargs) -> FastClock:
    return FastClock(HZ, time_factor, deadline_s=DEADLINE_S, service_deadline_s=SERVICE_S, **kwargs)


def report(handled_ns: int, *, next_due_ns: int | None = None, **kwargs) -> ControllerReport:
    fields = dict(episode=1, state_tick=0, command_tick=0, handled_until_ns=handled_ns)
    fields.update(kwargs)
    return ControllerReport(
        next_due_ns=handled_ns + TICK_NS if next_due_ns is None else next_due_ns, **fields
    )


FLYING = SimSide(running=True, episode=1, state_tick=0, command_tick=0)


def test_tick_times_are_exact_nanoseconds_without_drift():
    assert [tick_time_ns(k, 60) for k in (0, 1, 2, 3)] == [0, 16666666, 33333333, 50000000]
    assert tick_time_ns(60 * 3600, 60) == 3600 * 10**9  # an hour later, still exact


def test_outside_an_episode_the_clock_runs_free_one_tick_at_a_time_in_realtime():
    c = clock()  # a time factor of 1000 in an episode
    idle = SimSide(running=False, episode=0, state_tick=None, command_tick=0)
    assert c.poll(0.0, idle) is Action.ADVANCE
    assert c.advanced(0.0) == TICK_NS and c.tick_pending
    assert c.poll(0.0, idle) is Action.TICK
    c.ticked()
    step_s = (tick_time_ns(2, HZ) - TICK_NS) * 1e-9 / IDLE_TIME_FACTOR
    assert c.poll(0.9 * step_s, idle) is None and c.wake_s == pytest.approx(step_s)
    assert c.poll(step_s, idle) is Action.ADVANCE and c.target_ns == tick_time_ns(2, HZ)


def test_in_an_episode_the_clock_waits_for_the_controller_at_each_instant():
    c = clock()
    assert c.poll(0.0, FLYING) is None  # no report yet
    c.on_report(report(0, next_due_ns=TICK_NS))  # done with t = 0, next tick at the sim's
    assert c.poll(0.0, FLYING) is Action.ADVANCE
    c.advanced(0.0)
    # /clock is at the first tick; the control tick due there has not run: no step yet
    assert c.poll(0.0, FLYING) is None
    # it ran and published command 1, which has not arrived
    c.on_report(report(TICK_NS, command_tick=1))
    assert c.poll(0.0, FLYING) is None
    arrived = SimSide(running=True, episode=1, state_tick=0, command_tick=1)
    assert c.poll(0.0, arrived) is Action.TICK
    c.ticked()
    # the step published state 1; the clock does not wait for the controller to have it (a
    # control tick waits for its own state: lander_core.sim_time.expected_state_ns)
    stepped = SimSide(running=True, episode=1, state_tick=1, command_tick=1)
    assert c._blocked(stepped, moving=True) is None
    assert c.poll(0.0, stepped) is None  # ready, but a step of wall time per 1000 is not up
    step_s = (tick_time_ns(2, HZ) - TICK_NS) * 1e-9 / 1000.0
    assert c.wake_s == pytest.approx(step_s)  # when to ask again with nothing new
    assert c.poll(1.0, stepped) is Action.ADVANCE and c.target_ns == tick_time_ns(2, HZ)


def test_a_control_tick_between_two_simulator_ticks_gets_its_own_instant():
    c = clock()
    half_ns = TICK_NS // 2  # a 120 Hz controller
    c.on_report(report(0, next_due_ns=half_ns))
    assert c.target_ns == half_ns
    assert c.poll(0.0, FLYING) is Action.ADVANCE
    assert c.advanced(0.0) == half_ns and not c.tick_pending  # no simulator tick there
    c.on_report(report(half_ns, next_due_ns=2 * half_ns))
    assert c.poll(1.0, FLYING) is Action.ADVANCE
    assert c.advanced(1.0) == TICK_NS and c.tick_pending
    # a control tick due a few nanoseconds before the simulator's is taken at the tick
    c.on_report(report(TICK_NS, next_due_ns=tick_time_ns(2, HZ) - MERGE_NS // 2))
    c.ticked()
    assert c.target_ns == tick_time_ns(2, HZ)


def test_a_report_of_an_earlier_episode_holds_the_clock():
    c = clock()
    c.on_report(report(0, episode=1, state_tick=7))
    new_episode = SimSide(running=True, episode=2, state_tick=0, command_tick=0)
    assert c.poll(0.0, new_episode) is None
    assert c._blocked(new_episode, moving=True) is Wait.STATE
    # a later state of the same episode does not: the controller's ticks wait for theirs
    later = SimSide(running=True, episode=1, state_tick=9, command_tick=0)
    assert c._blocked(later, moving=True) is None


def test_the_clock_moves_on_at_the_deadline_and_counts_the_miss():
    c = clock()
    c.on_report(report(0))
    c.poll(0.0, FLYING)
    c.advanced(0.0)
    assert c.poll(0.1, FLYING) is None  # the control tick at the first instant did not run
    assert c.wake_s == pytest.approx(0.1 + DEADLINE_S)  # asked again then at the latest
    assert c.poll(0.1 + DEADLINE_S - 0.01, FLYING) is None
    assert c.wake_s == pytest.approx(0.1 + DEADLINE_S)
    assert c.poll(0.1 + DEADLINE_S, FLYING) is Action.TICK
    assert (c.misses, c.last_miss) == (1, Wait.TICKS)
    c.reset_counts()
    assert c.misses == 0


def test_a_guidance_request_holds_the_clock_up_to_the_service_deadline_once():
    c = clock()
    busy = report(0, requests_sent=1, requests_answered=0)
    c.on_report(busy)
    assert c.poll(0.0, FLYING) is None
    assert c.poll(DEADLINE_S + 0.5, FLYING) is None  # the ordinary deadline does not apply
    assert c.poll(SERVICE_S + 0.1, FLYING) is Action.ADVANCE
    assert (c.misses, c.last_miss) == (1, Wait.REQUEST)
    c.advanced(SERVICE_S + 0.1)
    c.ticked()
    # the same request still unanswered no longer holds the clock
    c.on_report(report(TICK_NS, state_tick=0, requests_sent=1, requests_answered=0))
    assert c.poll(SERVICE_S + 0.2, FLYING) is Action.ADVANCE
    assert c.misses == 1


def test_the_clock_keeps_to_its_rate_and_makes_up_a_short_lag_only():
    factor = 2.0
    step_s = TICK_NS * 1e-9 / factor
    c = clock(time_factor=factor, barrier=False)  # in an episode, the rate limit alone
    flying = FLYING

    def move(wall_s: float) -> bool:
        if c.poll(wall_s, flying) is not Action.ADVANCE:
            return False
        c.advanced(wall_s)
        assert c.poll(wall_s, flying) is Action.TICK
        c.ticked()
        return True

    assert move(10.0)
    assert not move(10.0 + 0.9 * step_s)  # too early for a time factor of 2
    assert move(10.0 + 1.0001 * step_s)
    # after a stall of a second only CATCH_UP_S of wall time is made up at once
    wall = 11.0 + step_s
    quick = 0
    while move(wall):
        quick += 1
    assert quick == pytest.approx(CATCH_UP_S / step_s + 1, abs=1.5)


def test_without_the_barrier_a_running_episode_never_waits():
    c = clock(barrier=False)
    assert c.poll(0.0, FLYING) is Action.ADVANCE
    c.on_report(report(0, next_due_ns=TICK_NS // 2))
    assert c.target_ns == TICK_NS  # the controller's reports do not shape the clock
