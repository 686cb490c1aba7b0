"""The simulator's clock in fast mode: simulation time that never runs ahead of the controller.

In fast mode every node runs on the simulation time the simulator publishes on ``/clock``. If
that clock simply ran at ``time_factor`` times the wall clock, the controller's compute time and
the DDS latency would count ``time_factor`` times over in simulation time, and fast mode would be
a much harsher experiment than realtime. Here the clock moves only once the controller has done
its work for the current instant, so the scheduling a run gets is that of two separately
scheduled nodes in simulation time (their timers' phase and periods), and the machine's speed
sets only how fast the experiment runs.

The controller says what it has done in its timing reports (``ControlTiming``): every tick due
up to ``handled_until`` has run, the next is due at ``next_due``, the latest state it has is
``(episode, state_tick)``, it published commands up to ``command_tick``, and it has
``requests_sent - requests_answered`` guidance requests outstanding. The clock goes through two
kinds of instant:

- a simulator tick at t (every ``1 / publish_hz``): ``/clock`` is published at t; once every
  control tick due at or before t has run and its commands have arrived, the plant steps with
  the command in hand and the new state is published. So a control tick that falls on the
  simulator's tick acts on the state published before it (like a controller whose timer fires
  just before the simulator's), and one that falls between two ticks acts on the state of the
  tick before it;
- a control tick between two simulator ticks: ``/clock`` is published at its due time.

Before the clock moves past t, the controller must also have seen the running episode (its
first state: the controller then asks the guidance for a path) and have no request outstanding
(a guidance call costs no simulation time). That a control tick acts on the latest state is the
controller's side of the rule: on simulation time a tick whose state has not arrived yet waits
for it (:func:`lander_core.sim_time.expected_state_ns`), so the clock needs no acknowledgement
of every state. The clock moves to the next of those instants, never further, and no faster
than ``time_factor`` times the wall clock.

Nothing here polls: the node asks again when a report or a command arrives, and otherwise only
at :attr:`FastClock.wake_s` (the rate limit's next move, or a deadline).

If the controller does not report within ``deadline_s`` of wall time (``service_deadline_s``
while a guidance request is outstanding, or before its first report arrived), the clock moves on
anyway and the miss is counted:
the run then says the machine could not keep up instead of silently becoming another
experiment. A controller that sent no report at all during such a wait is taken as gone
(:attr:`FastClock.absent`): the clock runs free until its next report, so a stopped controller
costs one deadline, not one per step, and the simulator's own rule for a flight without
commands can end the episode. Outside an episode (no vehicle waiting or flying) the clock runs
free, at no more than :data:`IDLE_TIME_FACTOR` (between two episodes nothing is simulated, and
at ``time_factor`` the controller would tick hundreds of times for nothing in every pause).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

from lander_core.sim_time import MERGE_NS, tick_time_ns

#: The clock's largest rate outside an episode (with the barrier on), simulated s per wall s.
IDLE_TIME_FACTOR = 1.0
#: Wall time by which a clock that fell behind its rate may catch up, s.
CATCH_UP_S = 0.05


@dataclass(frozen=True)
class ControllerReport:
    """What the controller's latest timing report says (times in ns of simulation time)."""

    episode: int
    state_tick: int
    command_tick: int
    handled_until_ns: int
    next_due_ns: int
    requests_sent: int = 0
    requests_answered: int = 0

    @property
    def busy(self) -> bool:
        return self.requests_answered < self.requests_sent

    def done_until(self, t_ns: int) -> bool:
        """Every control tick due at or before ``t_ns`` has run."""
        return self.handled_until_ns >= t_ns or self.next_due_ns > t_ns


@dataclass(frozen=True)
class SimSide:
    """What the simulator knows when it asks: is an episode running, its number, the tick of
    the last state it published in it (None: none yet), the latest command tick received."""

    running: bool
    episode: int
    state_tick: int | None
    command_tick: int


class Action(enum.Enum):
    TICK = "tick"  # step the plant at the current time and publish the state
    ADVANCE = "advance"  # publish /clock at ``FastClock.target_ns``


class Wait(enum.Enum):
    """Why the clock cannot move yet (what a deadline miss is about)."""

    NO_REPORT = "no timing report from the controller"
    TICKS = "control ticks due not handled"
    COMMANDS = "commands published not received"
    STATE = "the running episode not seen by the controller"
    REQUEST = "guidance request outstanding"


class FastClock:
    """The decisions of the fast-mode clock; the node publishes and steps (see module doc)."""

    def __init__(
        self,
        publish_hz: int,
        time_factor: float,
        *,
        deadline_s: float,
        service_deadline_s: float,
        barrier: bool = True,
    ) -> None:
        self.publish_hz = int(publish_hz)
        self.time_factor = float(time_factor)
        self._factor = self.time_factor  # the rate the clock keeps to now
        self.deadline_s = float(deadline_s)
        self.service_deadline_s = float(service_deadline_s)
        self.barrier = barrier
        self.tick_index = 0  # the simulator tick the clock is at (or last passed)
        self.now_ns = 0
        self.tick_pending = False  # the clock is at a simulator tick not yet stepped
        self.report: ControllerReport | None = None
        self.misses = 0  # deadline misses since the last reset_counts()
        self.last_miss: Wait | None = None
        #: wall time at which :meth:`poll` may answer otherwise with no new report or command
        #: (None: only a message can change it); set by every :meth:`poll` that returns None
        self.wake_s: float | None = None
        self._due_wall_s: float | None = None  # wall time the last move was due
        self._blocked_since_s: float | None = None
        self._given_up_request = 0  # requests_sent value whose deadline already passed
        self._reports = 0  # reports received
        self._reports_when_blocked = 0
        #: the controller sent nothing during a whole deadline: not waited for until it reports
        self.absent = False

    @property
    def factor(self) -> float:
        """The rate the clock keeps to now: ``time_factor``, or less outside an episode."""
        return self._factor

    def reset_counts(self) -> None:
        self.misses = 0

    def on_report(self, report: ControllerReport) -> None:
        self.report = report
        self._reports += 1
        self.absent = False

    @property
    def next_tick_ns(self) -> int:
        return tick_time_ns(self.tick_index + 1, self.publish_hz)

    @property
    def target_ns(self) -> int:
        """The next instant the clock moves to: the next simulator tick or control tick."""
        tick = self.next_tick_ns
        r = self.report
        if not self.barrier or r is None or not (self.now_ns < r.next_due_ns < tick - MERGE_NS):
            return tick
        return r.next_due_ns

    def poll(self, wall_s: float, sim: SimSide) -> Action | None:
        """What to do now (None: wait; poll again on the next report or command, or at
        :attr:`wake_s`)."""
        self.wake_s = None
        if self.tick_pending:
            blocked = self._blocked(sim, moving=False)
            if blocked is not None and not self._expired(wall_s, blocked, sim):
                return None
            self._blocked_since_s = None
            return Action.TICK
        blocked = self._blocked(sim, moving=True)
        if blocked is not None and not self._expired(wall_s, blocked, sim):
            return None
        idle = self.barrier and not sim.running
        self._factor = min(self.time_factor, IDLE_TIME_FACTOR) if idle else self.time_factor
        step_s = (self.target_ns - self.now_ns) * 1e-9 / self._factor
        if self._due_wall_s is not None and wall_s < self._due_wall_s + step_s:
            self.wake_s = self._due_wall_s + step_s
            return None  # the barrier is clear; the rate limit is not
        self._blocked_since_s = None
        return Action.ADVANCE

    def advanced(self, wall_s: float) -> int:
        """The clock was published at :attr:`target_ns` at ``wall_s``; returns that time."""
        target = self.target_ns
        step_s = (target - self.now_ns) * 1e-9 / self._factor
        if self._due_wall_s is None:
            self._due_wall_s = wall_s
        else:  # on schedule; a lag is made up by at most CATCH_UP_S, so there are no bursts
            self._due_wall_s = max(self._due_wall_s + step_s, wall_s - CATCH_UP_S)
        if target == self.next_tick_ns:
            self.tick_index += 1
            self.tick_pending = True
        self.now_ns = target
        return target

    def ticked(self) -> None:
        self.tick_pending = False

    # --- internals ----------------------------------------------------------------------------

    def _blocked(self, sim: SimSide, *, moving: bool) -> Wait | None:
        if not self.barrier or not sim.running or self.absent:
            return None
        r = self.report
        if r is None:
            return Wait.NO_REPORT
        if not r.done_until(self.now_ns):
            return Wait.TICKS
        if r.episode == sim.episode and sim.command_tick < r.command_tick:
            return Wait.COMMANDS
        if not moving:
            return None
        if sim.state_tick is not None and r.episode != sim.episode:
            return Wait.STATE
        if r.busy and r.requests_sent != self._given_up_request:
            return Wait.REQUEST
        return None

    def _expired(self, wall_s: float, why: Wait, sim: SimSide) -> bool:
        # a guidance call, or a controller still joining (its first report), may take longer
        slow = why in (Wait.REQUEST, Wait.NO_REPORT)
        limit = self.service_deadline_s if slow else self.deadline_s
        if self._blocked_since_s is None:
            self._blocked_since_s = wall_s
            self._reports_when_blocked = self._reports
            self.wake_s = wall_s + limit
            return False
        if wall_s - self._blocked_since_s < limit:
            self.wake_s = self._blocked_since_s + limit
            return False
        if why is Wait.REQUEST and self.report is not None:
            self._given_up_request = self.report.requests_sent
        self.misses += 1
        self.last_miss = why
        self.absent = self._reports == self._reports_when_blocked
        self._blocked_since_s = None
        return True
