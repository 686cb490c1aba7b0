"""The simulator's tick grid on simulation time, shared by the simulator's fast clock
(:mod:`lander_sim.fast_clock`) and the controller that keeps in step with it.

Simulator tick ``k`` is at exactly ``k * 1e9 // publish_hz`` ns, so a long run does not drift. A
control tick acts on the state of the latest simulator tick strictly before it: a control tick
at a simulator tick's own instant (or within :data:`MERGE_NS` before it, which the clock takes at
that tick) runs before that tick's step, like a controller whose timer fires just before the
simulator's.
"""

from __future__ import annotations

__all__ = ["MERGE_NS", "expected_state_ns", "rate_of_states", "tick_time_ns"]

#: Control ticks this close before a simulator tick (ns) are taken as due at that tick. A 60 Hz
#: rclpy timer's period is a whole 16,666,666 ns, the simulator's ticks are 16,666,666.67 ns
#: apart on average, so a controller started in phase with the simulator drifts ahead of it by
#: 0.67 ns per tick (16 us over a campaign of 20 episodes); without the merge every tick would
#: take two /clock messages for one instant. A control tick just before a simulator tick and
#: one at it act on the same state (the one before), so the merge changes no command.
MERGE_NS = 1_000_000


def tick_time_ns(index: int, publish_hz: int) -> int:
    """Time of simulator tick ``index`` on the clock, ns (exact: no drift over long runs)."""
    return index * 1_000_000_000 // publish_hz


def expected_state_ns(t_ns: int, publish_hz: int) -> int:
    """The clock time of the state a control tick at ``t_ns`` acts on: that of the latest
    simulator tick strictly before it (a control tick at a simulator tick's own instant, or
    within :data:`MERGE_NS` before it, acts on the state of the tick before)."""
    index = (t_ns + MERGE_NS) * publish_hz // 1_000_000_000  # the last tick up to t_ns + merge
    if tick_time_ns(index, publish_hz) >= t_ns:  # that tick is the control tick's own instant
        index -= 1
    return tick_time_ns(max(index, 0), publish_hz)


def rate_of_states(t0_ns: int, tick0: int, t1_ns: int, tick1: int) -> int | None:
    """The simulator's tick rate (Hz) from two states' clock times and ticks, when both lie on
    the grid of :func:`tick_time_ns` at that rate (None: not known from these two)."""
    if tick1 <= tick0 or t1_ns <= t0_ns:
        return None
    hz = round((tick1 - tick0) * 1e9 / (t1_ns - t0_ns))
    if hz <= 0:
        return None
    for t_ns in (t0_ns, t1_ns):
        if tick_time_ns(round(t_ns * hz / 1e9), hz) != t_ns:
            return None
    return hz
