"""control_node against a fake simulator and a fake guidance service, in one executor.

The fake guidance answers every PlanPath request with a hover path: every node at the request's
initial position, at rest, with the thrust acceleration u = -g. On such a path the reference is
that point whatever the vehicle's position, so the controller's force is the PD law by hand:
F = m (K_p e_r + K_d e_v - g), with e_r = r_ref - r.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

pytest.importorskip("lander_msgs.srv", reason="lander_msgs not built")

from lander_msgs.msg import GuidancePath as PathMsg  # noqa: E402
from lander_msgs.msg import LanderState, ThrustCommand  # noqa: E402
from lander_msgs.srv import PlanPath  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402

from lander_control.config import ControllerConfig  # noqa: E402
from lander_control.control_node import ControlNode  # noqa: E402
from lander_core.profile import load_profile  # noqa: E402
from lander_core.scenario import load_scenario  # noqa: E402
from lander_core.sim_time import tick_time_ns  # noqa: E402
from lander_core.types import GuidancePath, GuidanceStatus, VehicleState  # noqa: E402
from lander_msgs_py import topics  # noqa: E402
from lander_msgs_py.convert import path_to_msg, state_to_msg  # noqa: E402
from tests.nodes.helpers import Graph, collect  # noqa: E402

pytestmark = pytest.mark.node

PROFILE_NAME = "gfoldlander"
SCENARIO_NAME = "table2-6"
PROFILE = load_profile(PROFILE_NAME)
SCENARIO = load_scenario(SCENARIO_NAME)
GAINS = ControllerConfig()  # the defaults of config/nodes/control.yaml
MASS_KG = PROFILE.body.dry_mass_kg + PROFILE.propellant.initial_mass_kg
G_M_S2 = float(-PROFILE.gravity_m_s2[2])
R0 = np.asarray(SCENARIO.initial_pos_m, dtype=float)
#: Relative tolerance on a force the SLSQP allocation (ftol 1e-12) should produce exactly.
FORCE_RTOL = 1e-3


def hover_path(pos_world_m: np.ndarray, t_f_s: float = 20.0, n: int = 301) -> GuidancePath:
    t = np.linspace(0.0, t_f_s, n)
    u = np.tile(-np.asarray(PROFILE.gravity_m_s2, dtype=float), (n, 1))
    return GuidancePath(
        t_s=t,
        pos_world_m=np.tile(pos_world_m, (n, 1)),
        vel_world_m_s=np.zeros((n, 3)),
        accel_thrust_m_s2=u,
        mass_kg=np.full(n, MASS_KG),
        sigma_m_s2=np.linalg.norm(u, axis=1),
        status=GuidanceStatus.OPTIMAL,
        fuel_kg=0.0,
        message="hover (test)",
        gravity_m_s2=np.asarray(PROFILE.gravity_m_s2, dtype=float),
    )


def state_msg(episode: int, tick: int, pos_world_m, phase: int) -> LanderState:
    state = VehicleState(
        t_s=tick / 60.0,
        tick=tick,
        pos_world_m=np.asarray(pos_world_m, dtype=float),
        vel_world_m_s=np.zeros(3),
        q_world_body=np.array([0.0, 0.0, 0.0, 1.0]),
        omega_world_rad_s=np.zeros(3),
        mass_kg=MASS_KG,
        com_body_m=np.zeros(3),
    )
    msg = state_to_msg(state, episode=episode, propellant_kg=PROFILE.propellant.initial_mass_kg)
    msg.phase = phase
    return msg


def upper_force_body_n(cmd: ThrustCommand) -> np.ndarray:
    """Net body-frame force of the four upper thrusters, with the profile's zeta_i."""
    return np.asarray(cmd.upper_n, dtype=float) @ PROFILE.thrusters.upper_directions_body


class Peers:
    """The control node, a fake simulator (states out, commands in) and a fake guidance."""

    def __init__(self, mode: str, *, plan_fails: bool = False, **extra) -> None:
        self.graph = Graph()
        self.plan_fails = plan_fails
        overrides = [
            Parameter("profile", value=PROFILE_NAME),
            Parameter("scenario", value=SCENARIO_NAME),
            Parameter("mode", value=mode),
            *(Parameter(k, value=v) for k, v in extra.items()),
        ]
        self.control = self.graph.add(
            ControlNode(context=self.graph.context, parameter_overrides=overrides)
        )
        self.sim = self.graph.node("fake_sim")
        self.state_pub = topics.publisher(self.sim, topics.STATE)
        self.commands: list[ThrustCommand] = collect(self.sim, ThrustCommand, topics.COMMAND.name)
        self.requests: list[PlanPath.Request] = []
        self.guidance = self.graph.node("fake_guidance")
        self.guidance.create_service(PlanPath, topics.PLAN_PATH.name, self._plan)
        assert self.graph.spin_until(
            lambda: (
                self.state_pub.get_subscription_count() > 0
                and self.sim.count_publishers(topics.COMMAND.name) > 0
            )
        ), "control_node never connected to the fake simulator"

    def _plan(self, req: PlanPath.Request, resp: PlanPath.Response) -> PlanPath.Response:
        self.requests.append(req)
        if self.plan_fails:
            resp.success, resp.status = False, PathMsg.STATUS_INFEASIBLE
            resp.message = "infeasible (test)"
            return resp
        p = req.initial_position
        resp.path = path_to_msg(hover_path(np.array([p.x, p.y, p.z])))
        resp.success, resp.status, resp.message = True, resp.path.status, "hover"
        return resp

    def commands_for(self, episode: int, state_tick: int) -> list[ThrustCommand]:
        return [c for c in self.commands if (c.episode, c.state_tick) == (episode, state_tick)]

    def send_until_answered(self, msg: LanderState, timeout_s: float = 10.0) -> ThrustCommand:
        """Publish ``msg`` (again every 50 ms, as the simulator does while waiting) until a
        command computed from its tick arrives."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            self.state_pub.publish(msg)
            if self.graph.spin_until(lambda: self.commands_for(msg.episode, msg.tick), 0.05):
                return self.commands_for(msg.episode, msg.tick)[0]
        raise AssertionError(f"no command for state tick {msg.tick} in {timeout_s} s")

    def spin_for(self, seconds: float) -> None:
        self.graph.spin_until(lambda: False, seconds)

    def close(self) -> None:
        self.graph.close()


@pytest.fixture
def realtime():
    peers = Peers("realtime")
    yield peers
    peers.close()


@pytest.fixture
def lockstep():
    peers = Peers("lockstep")
    yield peers
    peers.close()


def test_new_episode_requests_a_plan_from_the_state_to_the_scenario_target(lockstep):
    first = lockstep.send_until_answered(state_msg(1, 0, R0, LanderState.PHASE_WAITING))
    assert first.episode == 1
    assert len(lockstep.requests) == 1
    req = lockstep.requests[0]
    assert req.profile == PROFILE_NAME
    p, t = req.initial_position, req.target_position
    np.testing.assert_allclose([p.x, p.y, p.z], R0, atol=1e-12)
    np.testing.assert_allclose([t.x, t.y, t.z], SCENARIO.target_pos_m, atol=1e-12)
    v = req.initial_velocity
    np.testing.assert_allclose([v.x, v.y, v.z], 0.0, atol=1e-12)
    # More states of the same episode ask for nothing; a new episode asks again, from its state.
    lockstep.send_until_answered(state_msg(1, 1, R0, LanderState.PHASE_FLYING))
    assert len(lockstep.requests) == 1
    r0_next = R0 + np.array([5.0, -3.0, 2.0])
    second = lockstep.send_until_answered(state_msg(2, 0, r0_next, LanderState.PHASE_WAITING))
    assert len(lockstep.requests) == 2
    p = lockstep.requests[1].initial_position
    np.testing.assert_allclose([p.x, p.y, p.z], r0_next, atol=1e-12)
    assert second.episode == 2
    assert second.tick == 1, "the controller tick counter restarts with each episode"


def test_realtime_commands_follow_the_states_and_go_off_when_states_stop(realtime):
    # Released from WAITING once the plan is in.
    first = realtime.send_until_answered(state_msg(1, 0, R0, LanderState.PHASE_WAITING))
    assert not first.thrust_off
    # A fake simulator on a 60 Hz wall timer, hovering at the reference.
    sent: list[int] = []

    def publish_state() -> None:
        sent.append(len(sent) + 1)
        realtime.state_pub.publish(state_msg(1, sent[-1], R0, LanderState.PHASE_FLYING))

    n_before = len(realtime.commands)
    timer = realtime.sim.create_timer(1.0 / 60.0, publish_state)
    assert realtime.graph.spin_until(
        lambda: sum(not c.thrust_off for c in realtime.commands[n_before:]) >= 15, 10.0
    ), "fewer than 15 commands while the states kept coming"
    timer.cancel()
    realtime.sim.destroy_timer(timer)
    last_tick = sent[-1]
    flying = realtime.commands[n_before:]
    assert all(c.episode == 1 for c in flying)
    assert {c.state_tick for c in flying} <= set(sent) | {0}
    assert all(b.state_tick >= a.state_tick for a, b in zip(flying, flying[1:], strict=False))
    assert all(b.tick == a.tick + 1 for a, b in zip(flying, flying[1:], strict=False))
    for c in flying:
        if not c.thrust_off:  # at the reference, upright, at rest: the lower thrusters carry m g
            assert sum(c.lower_n) == pytest.approx(MASS_KG * G_M_S2, rel=FORCE_RTOL)

    # No more states: the commands turn all off, for the last state, and stay off.
    n_on = len(realtime.commands)
    assert realtime.graph.spin_until(
        lambda: sum(c.thrust_off for c in realtime.commands[n_on:]) >= 10, 5.0
    ), "fewer than 10 thrust_off commands after the states stopped"
    after = realtime.commands[n_on:]
    off = [c for c in after if c.thrust_off]
    assert all(c.thrust_off for c in after[after.index(off[0]) :])
    for c in off:
        assert c.state_tick == last_tick and c.episode == 1
        np.testing.assert_array_equal(c.upper_n, 0.0)
        np.testing.assert_array_equal(c.lower_n, 0.0)
    assert all(b.tick == a.tick + 1 for a, b in zip(after, after[1:], strict=False))
    # The last state is used for at most stale_state_timeout_s worth of controller ticks
    # (timer ticks are never made up for, so a busy machine gives fewer, never more).
    on_last = [c for c in realtime.commands if c.state_tick == last_tick and not c.thrust_off]
    assert len(on_last) <= GAINS.stale_state_timeout_s / GAINS.period_s + 1


class SimClock:
    """Drives the controller's ROS time on ``/clock``, one control period per step.

    Step k puts the clock at (k + 0.5) periods, so each step passes exactly one tick of the
    controller's timer and the timer fires once per step.
    """

    def __init__(self, peers: Peers, first_step: int = 60) -> None:
        self.peers = peers
        self.period_ns = int(GAINS.period_s * 1e9)
        self.pub = peers.sim.create_publisher(Clock, "/clock", 10)
        assert peers.graph.spin_until(lambda: self.pub.get_subscription_count() > 0)
        self.step = first_step - 1
        self.advance()

    @property
    def now_ns(self) -> int:
        return (self.step * 2 + 1) * self.period_ns // 2

    def advance(self, wait_s: float = 5.0) -> list[ThrustCommand]:
        """One step; returns the commands published for it (waits up to ``wait_s`` for one)."""
        self.step += 1
        n = len(self.peers.commands)
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(self.now_ns, 10**9)
        self.pub.publish(msg)
        control_clock = self.peers.control.get_clock()
        assert self.peers.graph.spin_until(
            lambda: control_clock.now().nanoseconds == self.now_ns, 5.0
        ), f"the controller's clock never reached step {self.step}"
        self.peers.graph.spin_until(lambda: len(self.peers.commands) > n, wait_s)
        return self.peers.commands[n:]

    def one_command(self) -> ThrustCommand:
        """One step that must give exactly one command (one tick of the controller's timer)."""
        commands = self.advance()
        assert len(commands) == 1, f"{len(commands)} commands for one controller tick"
        return commands[0]


def test_on_sim_time_a_state_goes_stale_after_stale_state_timeout_s_of_ros_time():
    peers = Peers("fast", use_sim_time=True)
    try:
        clock = SimClock(peers)
        # Held at r_0 until the plan is in, then released: one command per clock step.
        peers.state_pub.publish(state_msg(1, 0, R0, LanderState.PHASE_WAITING))
        for _ in range(300):
            if clock.advance(wait_s=0.05):
                break
        assert peers.commands and not peers.commands[-1].thrust_off, "never released"
        for tick in range(1, 6):
            peers.state_pub.publish(state_msg(1, tick, R0, LanderState.PHASE_FLYING))
            published_ns = clock.now_ns
            assert not clock.one_command().thrust_off
        # The states stop at tick 5: the first all-off command is the first tick whose ROS time
        # is more than stale_state_timeout_s after the state came in (one tick after it was
        # published at the latest), and every command after it is all off too.
        stale_ticks = math.floor(GAINS.stale_state_timeout_s / GAINS.period_s) + 1
        steps = []
        while not steps or not steps[-1].thrust_off:
            steps.append(clock.one_command())
            assert len(steps) <= stale_ticks + 2, "the state never went stale"
        steps += [clock.one_command() for _ in range(5)]
        first_off = next(c for c in steps if c.thrust_off)
        off_ns = first_off.header.stamp.sec * 10**9 + first_off.header.stamp.nanosec
        assert (off_ns - published_ns) // clock.period_ns in (stale_ticks, stale_ticks + 1)
        assert all(c.thrust_off for c in steps[steps.index(first_off) :])
        assert all(not c.thrust_off for c in steps[: steps.index(first_off)])
        assert all(c.state_tick == 5 and c.episode == 1 for c in steps)
        assert all(b.tick == a.tick + 1 for a, b in zip(steps, steps[1:], strict=False))
    finally:
        peers.close()


def test_commands_correct_a_position_error_in_the_right_direction(lockstep):
    m, kp = MASS_KG, GAINS.kp_position
    at_ref = lockstep.send_until_answered(state_msg(1, 0, R0, LanderState.PHASE_WAITING))
    assert sum(at_ref.lower_n) == pytest.approx(m * G_M_S2, rel=FORCE_RTOL)
    np.testing.assert_allclose(upper_force_body_n(at_ref), 0.0, atol=FORCE_RTOL * m * G_M_S2)

    # 1 m below the reference: K_p * 1 m more upward acceleration, from the lower thrusters.
    below = lockstep.send_until_answered(
        state_msg(1, 1, R0 - [0.0, 0.0, 1.0], LanderState.PHASE_FLYING)
    )
    assert sum(below.lower_n) - sum(at_ref.lower_n) == pytest.approx(kp * m, rel=0.01)
    np.testing.assert_allclose(upper_force_body_n(below), 0.0, atol=FORCE_RTOL * m * G_M_S2)

    # 1 m towards +x: the upper thrusters push towards -x with K_p * m * 1 m; still hovering.
    beside = lockstep.send_until_answered(
        state_msg(1, 2, R0 + [1.0, 0.0, 0.0], LanderState.PHASE_FLYING)
    )
    force = upper_force_body_n(beside)
    assert force[0] < 0.0
    assert force[0] == pytest.approx(-kp * m, rel=0.01)
    assert abs(force[1]) < 0.01 * kp * m
    assert sum(beside.lower_n) == pytest.approx(m * G_M_S2, rel=0.01)
    for cmd in (at_ref, below, beside):
        assert not cmd.thrust_off and cmd.episode == 1


def test_lockstep_answers_each_state_exactly_once(lockstep):
    lockstep.send_until_answered(state_msg(1, 0, R0, LanderState.PHASE_WAITING))
    for _ in range(3):  # the simulator republishes the waiting state: no new answer
        lockstep.state_pub.publish(state_msg(1, 0, R0, LanderState.PHASE_WAITING))
    for tick in range(1, 9):
        msg = state_msg(1, tick, R0, LanderState.PHASE_FLYING)
        lockstep.send_until_answered(msg)
        lockstep.state_pub.publish(msg)  # a duplicate of a state already answered
    ended = state_msg(1, 9, R0, LanderState.PHASE_ENDED)
    lockstep.state_pub.publish(ended)
    lockstep.spin_for(0.4)
    assert [c.state_tick for c in lockstep.commands] == list(range(9))
    assert [c.tick for c in lockstep.commands] == list(range(1, 10))
    assert all(c.episode == 1 and not c.thrust_off for c in lockstep.commands)
    assert len(lockstep.requests) == 1


def test_no_path_means_every_thruster_off():
    peers = Peers("lockstep", plan_fails=True)
    try:
        off = peers.send_until_answered(state_msg(1, 0, R0, LanderState.PHASE_WAITING))
        assert off.thrust_off and off.episode == 1
        np.testing.assert_array_equal(np.concatenate([off.upper_n, off.lower_n]), 0.0)
        later = peers.send_until_answered(state_msg(1, 1, R0, LanderState.PHASE_FLYING))
        assert later.thrust_off
        np.testing.assert_array_equal(np.concatenate([later.upper_n, later.lower_n]), 0.0)
        assert len(peers.requests) == 1
    finally:
        peers.close()


# --- timing reports ---------------------------------------------------------------------------


def _ns(stamp) -> int:
    return stamp.sec * 10**9 + stamp.nanosec


def test_on_sim_time_the_timing_reports_say_what_the_controller_has_done():
    from lander_msgs.msg import ControlTiming

    peers = Peers("fast", use_sim_time=True)
    try:
        reports: list[ControlTiming] = collect(peers.sim, ControlTiming, topics.TIMING.name)
        clock = SimClock(peers)
        period_ns = clock.period_ns
        # A state: a STATE report names it; the plan request it starts is outstanding or done.
        peers.state_pub.publish(state_msg(1, 0, R0, LanderState.PHASE_WAITING))
        assert peers.graph.spin_until(
            lambda: any(r.event == ControlTiming.EVENT_STATE for r in reports)
        )
        state_report = next(r for r in reports if r.event == ControlTiming.EVENT_STATE)
        assert (state_report.episode, state_report.state_tick) == (1, 0)
        assert state_report.requests_sent == 1 and state_report.mode == "fast"
        assert peers.graph.spin_until(
            lambda: any(r.event == ControlTiming.EVENT_PLAN for r in reports)
        ), "no report after the guidance answer"
        plan_report = next(r for r in reports if r.event == ControlTiming.EVENT_PLAN)
        assert (plan_report.requests_sent, plan_report.requests_answered) == (1, 1)

        # Each clock step passes one control tick: one TIMER report, done up to that time.
        for _ in range(5):
            n = len(reports)
            clock.advance(wait_s=0.2)
            assert peers.graph.spin_until(
                lambda n=n: any(r.event == ControlTiming.EVENT_TIMER for r in reports[n:])
            )
            (tick,) = [r for r in reports[n:] if r.event == ControlTiming.EVENT_TIMER]
            assert _ns(tick.handled_until) == clock.now_ns and tick.skipped == 0
            assert _ns(tick.due) == clock.now_ns - period_ns // 2  # due half a period earlier
            assert tick.lateness_s == pytest.approx(0.5 * period_ns * 1e-9, abs=1e-9)
            assert _ns(tick.next_due) == _ns(tick.due) + period_ns
            # it names the command that tick published (the plan is in: the vehicle is released)
            assert tick.command_tick >= 1
            assert peers.graph.spin_until(
                lambda t=tick: any(c.tick == t.command_tick for c in peers.commands)
            )
            assert tick.period_s == pytest.approx(GAINS.period_s)

        # A clock message with no tick due, before the next tick the last report named: that
        # report says so already, so none follows (the clock moves on with no round trip).
        n = len(reports)
        quarter_ns = clock.now_ns + period_ns // 4
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(quarter_ns, 10**9)
        clock.pub.publish(msg)
        control_clock = peers.control.get_clock()
        assert peers.graph.spin_until(lambda: control_clock.now().nanoseconds == quarter_ns)
        peers.graph.spin_until(lambda: len(reports) > n, 0.3)
        assert reports[n:] == []
        assert _ns(reports[-1].next_due) > quarter_ns

        # A clock that jumps three periods: the timer runs once and reports two ticks dropped.
        n = len(reports)
        clock.step += 2
        clock.advance(wait_s=0.2)
        assert peers.graph.spin_until(
            lambda: any(r.event == ControlTiming.EVENT_TIMER for r in reports[n:])
        )
        (late,) = [r for r in reports[n:] if r.event == ControlTiming.EVENT_TIMER]
        assert late.skipped == 2
        assert late.lateness_s == pytest.approx(2.5 * period_ns * 1e-9, abs=1e-9)
    finally:
        peers.close()


def test_on_sim_time_a_tick_waits_for_the_state_of_the_simulator_tick_before_it():
    """States stamped on the simulator's 60 Hz grid: the controller learns the grid, and a tick
    whose state (that of the latest simulator tick before it) has not arrived runs when it does,
    on that state, as it would have in realtime."""
    from lander_msgs.msg import ControlTiming

    peers = Peers("fast", use_sim_time=True)
    try:
        reports: list[ControlTiming] = collect(peers.sim, ControlTiming, topics.TIMING.name)
        clock = SimClock(peers)  # clock at (k + 1/2) periods: the tick acts on state k

        def stamped(tick: int, phase: int) -> LanderState:
            msg = state_msg(1, tick, R0, phase)
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(tick_time_ns(tick, 60), 10**9)
            return msg

        def publish(tick: int, phase: int = LanderState.PHASE_FLYING) -> None:
            peers.state_pub.publish(stamped(tick, phase))
            control = peers.control
            assert peers.graph.spin_until(
                lambda: control._state_msg is not None and control._state_msg.tick == tick
            )

        publish(clock.step - 1, LanderState.PHASE_WAITING)
        assert peers.graph.spin_until(
            lambda: any(r.event == ControlTiming.EVENT_PLAN for r in reports)
        ), "no plan"
        publish(clock.step)  # two states on the grid: the rate is known
        assert peers.control._sim_hz == 60
        for _ in range(3):  # the simulator steps tick k + 1, then the clock moves past it
            publish(clock.step + 1)
            (cmd,) = clock.advance()
            assert cmd.state_tick == clock.step
        assert peers.graph.spin_until(
            lambda: any(_ns(r.handled_until) == clock.now_ns for r in reports)
        )  # the last tick's report is in
        # The clock first this time: the tick waits, with no command and no TIMER report ...
        n, m = len(peers.commands), len(reports)
        clock.advance(wait_s=0.3)
        assert peers.commands[n:] == []
        assert [r for r in reports[m:] if r.event == ControlTiming.EVENT_TIMER] == []
        # ... until its state is in: then it runs, on that state
        waited_for = clock.step
        peers.state_pub.publish(stamped(waited_for, LanderState.PHASE_FLYING))
        assert peers.graph.spin_until(lambda: len(peers.commands) > n)
        (cmd,) = peers.commands[n:]
        assert cmd.state_tick == waited_for
        assert peers.graph.spin_until(
            lambda: any(r.event == ControlTiming.EVENT_TIMER for r in reports[m:])
        )
        (tick,) = [r for r in reports[m:] if r.event == ControlTiming.EVENT_TIMER]
        assert _ns(tick.handled_until) == clock.now_ns and tick.state_tick == waited_for
        # a state that never comes holds a tick only until the next one: it runs then, on the
        # latest state, and so does the next (the states are two ticks behind: not waited for)
        n = len(peers.commands)
        clock.advance(wait_s=0.3)
        assert peers.commands[n:] == []
        clock.advance(wait_s=0.3)
        assert peers.graph.spin_until(lambda: len(peers.commands) >= n + 2)
        assert [c.state_tick for c in peers.commands[n:]] == [waited_for, waited_for]
    finally:
        peers.close()


def test_in_lockstep_each_answer_is_followed_by_one_timing_report(lockstep):
    from lander_msgs.msg import ControlTiming

    reports: list[ControlTiming] = collect(lockstep.sim, ControlTiming, topics.TIMING.name)
    lockstep.send_until_answered(state_msg(1, 0, R0, LanderState.PHASE_WAITING))
    for tick in range(1, 6):
        lockstep.send_until_answered(state_msg(1, tick, R0, LanderState.PHASE_FLYING))
    assert lockstep.graph.spin_until(lambda: len(reports) >= 6, 5.0)
    lockstep.spin_for(0.2)
    assert [r.state_tick for r in reports] == list(range(6))
    assert all(r.event == ControlTiming.EVENT_TIMER and r.skipped == 0 for r in reports)
    assert [r.command_tick for r in reports] == list(range(1, 7))
    assert {r.mode for r in reports} == {"lockstep"}


def test_the_gnc_parameter_sets_the_controller_and_the_plan_request():
    from lander_control.config import AttitudeReferenceMode
    from lander_control.gnc import load_gnc

    improved = load_gnc("improved").controller_config(PROFILE_NAME)
    # an explicit parameter wins over the GNC's choice
    peers = Peers("lockstep", gnc="improved", allocation_method="slsqp")
    try:
        config = peers.control.config
        assert config.attitude_reference is AttitudeReferenceMode.THRUST
        assert config.kp_position == improved.kp_position != GAINS.kp_position
        assert config.allocation_method.value == "slsqp"
        peers.send_until_answered(state_msg(1, 0, R0, LanderState.PHASE_WAITING))
        (req,) = peers.requests
        assert req.max_thrust_tilt_deg == improved.attitude_max_tilt_deg
        assert req.thrust_margin > 0.0 and req.max_lateral_jerk_m_s3 > 0.0
        assert req.terminal_gate_height_m > 0.0 and req.terminal_descent_speed_m_s > 0.0
    finally:
        peers.close()
    peers = Peers("lockstep")  # the default: the paper's GNC, its request unchanged
    try:
        assert peers.control.config == GAINS
        peers.send_until_answered(state_msg(1, 0, R0, LanderState.PHASE_WAITING))
        (req,) = peers.requests
        assert (req.max_thrust_tilt_deg, req.thrust_margin, req.terminal_gate_height_m) == (0, 0, 0)
    finally:
        peers.close()
