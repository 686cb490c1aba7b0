"""sim_node with a fake controller in one executor: reset, release, clipping, refusal, lockstep,
/clock in fast mode.

The scenario is written in ``tmp_path``: released at rest 3 m above its target, still air, with a
short settle window, so an episode flown with every thruster off ends within about two simulated
seconds (the vehicle drops onto the ground).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

pytest.importorskip("lander_msgs.srv", reason="lander_msgs not built")

from lander_msgs.msg import AppliedThrust, EpisodeStatus, LanderState, ThrustCommand  # noqa: E402
from lander_msgs.srv import ResetEpisode  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402

from lander_core.profile import load_profile  # noqa: E402
from lander_core.sim_time import expected_state_ns  # noqa: E402
from lander_msgs_py import topics  # noqa: E402
from lander_msgs_py.convert import time_s  # noqa: E402
from lander_sim.sim_node import DEADLINE_POLL_S, SimNode  # noqa: E402
from tests.nodes.helpers import Graph, call, collect  # noqa: E402

pytestmark = pytest.mark.node

PROFILE_NAME = "paper"
PROFILE = load_profile(PROFILE_NAME)
CLIP = PROFILE.thrusters.clip
WET_MASS_KG = PROFILE.body.dry_mass_kg + PROFILE.propellant.initial_mass_kg
TARGET_M = np.array([-40.0, -10.0, -1.18])
R0_M = TARGET_M + np.array([0.0, 0.0, 3.0])
PUBLISH_DT_S = 1.0 / 60.0  # config/nodes/sim.yaml publish_hz
COMMAND_TIMEOUT_S = 0.5  # config/nodes/sim.yaml command_timeout_s


@pytest.fixture
def drop_scenario(tmp_path):
    path = tmp_path / "drop.yaml"
    path.write_text(
        yaml.safe_dump(
            {
                "name": "drop",
                "description": "released at rest 3 m above the target, thrust off",
                "wind": "wind1",
                "initial": {"position_m": R0_M.tolist(), "velocity_m_s": [0.0, 0.0, 0.0]},
                "target": {"position_m": TARGET_M.tolist(), "velocity_m_s": [0.0, 0.0, 0.0]},
                "constraints": {"max_propellant_fraction": 0.7},
                "episode": {
                    "timeout_s": 10.0,
                    "settle_window_s": 0.5,
                    "settle_speed_m_s": 0.01,
                    "max_tilt_deg": 15.0,
                    "bounds_m": {"min": [-100.0, -100.0, -20.0], "max": [100.0, 100.0, 100.0]},
                },
            }
        )
    )
    return str(path)


class SimPeers:
    """The sim node and a fake controller node that records what the simulator publishes."""

    def __init__(self, scenario: str, mode: str, **extra) -> None:
        self.graph = Graph()
        overrides = [
            Parameter("profile", value=PROFILE_NAME),
            Parameter("scenario", value=scenario),
            Parameter("mode", value=mode),
            *(Parameter(k, value=v) for k, v in extra.items()),
        ]
        self.sim = self.graph.add(
            SimNode(context=self.graph.context, parameter_overrides=overrides)
        )
        self.peer = self.graph.node("fake_control")
        self.states: list[LanderState] = collect(self.peer, LanderState, topics.STATE.name)
        self.applied: list[AppliedThrust] = collect(self.peer, AppliedThrust, topics.APPLIED.name)
        self.statuses: list[EpisodeStatus] = collect(self.peer, EpisodeStatus, topics.STATUS.name)
        self.cmd_pub = topics.publisher(self.peer, topics.COMMAND)
        self.reset_client = self.peer.create_client(ResetEpisode, topics.RESET.name)
        self._cmd_tick = 0
        assert self.graph.spin_until(
            lambda: (
                self.cmd_pub.get_subscription_count() > 0
                and self.peer.count_publishers(topics.STATE.name) > 0
                and self.peer.count_publishers(topics.APPLIED.name) > 0
                and self.peer.count_publishers(topics.STATUS.name) > 0
            )
        ), "sim_node never connected to the fake controller"

    def reset(self, episode: int) -> ResetEpisode.Response:
        return call(self.graph, self.reset_client, ResetEpisode.Request(episode=episode))

    def command(self, state_tick: int, upper=(0.0,) * 4, lower=(0.0,) * 4, episode: int = 1):
        self._cmd_tick += 1
        msg = ThrustCommand(episode=episode, tick=self._cmd_tick, state_tick=state_tick)
        msg.upper_n = np.asarray(upper, dtype=float)
        msg.lower_n = np.asarray(lower, dtype=float)
        self.cmd_pub.publish(msg)
        return msg

    def late_status(self) -> list[EpisodeStatus]:
        """A new latched subscriber: receives the last status published."""
        node = self.graph.node(f"late_{len(self.graph.nodes)}")
        received = collect(node, EpisodeStatus, topics.STATUS.name, topics.STATUS.qos())
        assert self.graph.spin_until(lambda: received, 5.0), "no latched EpisodeStatus"
        return received

    def wait_state(self, predicate, timeout_s: float = 5.0) -> LanderState:
        assert self.graph.spin_until(lambda: any(predicate(s) for s in self.states), timeout_s)
        return next(s for s in self.states if predicate(s))

    def spin_for(self, seconds: float) -> None:
        self.graph.spin_until(lambda: False, seconds)

    def close(self) -> None:
        self.graph.close()


@pytest.fixture
def make_peers():
    made = []

    def make(scenario, mode, **extra):
        made.append(SimPeers(scenario, mode, **extra))
        return made[-1]

    yield make
    for peers in made:
        peers.close()


def _pos(msg) -> np.ndarray:
    return np.array([msg.position.x, msg.position.y, msg.position.z])


@pytest.mark.parametrize("mode", ["realtime", "lockstep"])
def test_reset_holds_the_vehicle_waiting_at_r0_with_a_latched_status(
    make_peers, drop_scenario, mode
):
    p = make_peers(drop_scenario, mode)
    resp = p.reset(1)
    assert resp.success, resp.message
    # Held: several WAITING states (republished while waiting), all tick 0 at r_0, at rest.
    assert p.graph.spin_until(lambda: len(p.states) >= 4, 5.0)
    p.spin_for(0.2)
    assert p.applied == []
    for s in p.states:
        assert (s.episode, s.tick, s.phase) == (1, 0, LanderState.PHASE_WAITING)
        assert s.t_s == 0.0
        np.testing.assert_allclose(_pos(s), R0_M, atol=1e-6)
        v = s.velocity
        np.testing.assert_allclose([v.x, v.y, v.z], 0.0, atol=1e-9)
        assert s.mass_kg == pytest.approx(WET_MASS_KG, rel=1e-9)
        assert s.propellant_kg == pytest.approx(PROFILE.propellant.initial_mass_kg, rel=1e-9)
        o = s.orientation
        np.testing.assert_allclose([o.x, o.y, o.z, o.w], [0.0, 0.0, 0.0, 1.0], atol=1e-9)
    status = p.late_status()[-1]
    assert (status.episode, status.phase) == (1, LanderState.PHASE_WAITING)
    assert status.outcome == EpisodeStatus.OUTCOME_NONE
    assert (status.tick, status.stale_commands, status.rejected_commands) == (0, 0, 0)


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_a_valid_command_releases_and_the_applied_thrust_is_clipped(
    make_peers, drop_scenario, mode
):
    p = make_peers(drop_scenario, mode)
    assert p.reset(1).success
    p.wait_state(lambda s: s.phase == LanderState.PHASE_WAITING)
    # off (0), below off_below_n (off), between off_below_n and min_on_n (raised), above max_n
    upper = [0.0, 0.5 * CLIP.off_below_n, 0.5 * (CLIP.off_below_n + CLIP.min_on_n), 2 * CLIP.max_n]
    lower = [0.5 * (CLIP.min_on_n + CLIP.max_n)] * 4
    assert 0.0 < CLIP.off_below_n < CLIP.min_on_n < CLIP.max_n  # the cases above are distinct
    cmd = p.command(0, upper, lower)
    flying = p.wait_state(lambda s: s.tick == 1)
    assert flying.phase == LanderState.PHASE_FLYING and flying.episode == 1
    assert flying.t_s == pytest.approx(PUBLISH_DT_S, abs=1e-9)
    assert p.graph.spin_until(lambda: p.applied, 2.0)
    applied = p.applied[0]
    np.testing.assert_allclose(applied.upper_n, [0.0, 0.0, CLIP.min_on_n, CLIP.max_n], rtol=1e-12)
    np.testing.assert_allclose(applied.lower_n, lower, rtol=1e-12)
    assert (applied.episode, applied.tick, applied.command_tick) == (1, 0, cmd.tick)
    assert not applied.stale
    total_n = CLIP.min_on_n + CLIP.max_n + sum(lower)
    assert applied.mass_flow_kg_s == pytest.approx(
        PROFILE.propellant.alpha_kg_per_n_s * total_n, rel=1e-12
    )
    # The propellant burned over the tick is alpha * sum(T) * dt.
    burned = PROFILE.propellant.initial_mass_kg - flying.propellant_kg
    assert burned == pytest.approx(applied.mass_flow_kg_s * PUBLISH_DT_S, rel=1e-6)
    status = p.late_status()[-1]
    assert (status.episode, status.phase, status.tick) == (1, LanderState.PHASE_FLYING, 1)
    if mode == "realtime":  # no waiting for commands: the held command is applied tick after tick
        (timer,) = list(p.sim.timers)
        # on a wall timer at 60 Hz (its period in whole nanoseconds)
        assert timer.timer_period_ns == pytest.approx(PUBLISH_DT_S * 1e9, abs=1.0)
        assert p.graph.spin_until(lambda: len(p.applied) >= 11, 5.0), "stopped stepping"
        ticks = [s.tick for s in p.states if s.phase != LanderState.PHASE_WAITING]
        assert ticks == list(range(1, len(ticks) + 1))
        flying_t_s = [s.t_s for s in p.states if s.phase != LanderState.PHASE_WAITING]
        np.testing.assert_allclose(flying_t_s, np.array(ticks) * PUBLISH_DT_S, atol=1e-9)
        # until command_timeout_s of simulation time has passed (30 ticks; then stale, all off)
        held = [a for a in p.applied if a.tick < COMMAND_TIMEOUT_S / PUBLISH_DT_S]
        assert len(held) >= 10
        for a in held:
            assert a.command_tick == cmd.tick and not a.stale
            np.testing.assert_allclose(a.upper_n, applied.upper_n, rtol=1e-12)


def test_lockstep_steps_only_on_the_command_for_the_current_state(make_peers, drop_scenario):
    p = make_peers(drop_scenario, "lockstep")
    assert p.reset(1).success
    p.wait_state(lambda s: s.phase == LanderState.PHASE_WAITING)
    p.command(0)
    p.wait_state(lambda s: s.tick == 1)
    assert p.graph.spin_until(lambda: len(p.applied) == 1, 2.0)
    n_states, n_applied = len(p.states), len(p.applied)
    p.command(0)  # computed from an older state
    p.command(7)  # from a state that does not exist yet
    p.command(1, episode=2)  # right tick, wrong episode
    p.spin_for(0.4)
    assert len(p.states) == n_states and len(p.applied) == n_applied, "stepped on a mismatch"
    for tick in range(1, 6):
        p.command(tick)
        p.wait_state(lambda s, t=tick: s.tick == t + 1)
    p.spin_for(0.2)
    new = p.states[n_states:]
    assert [s.tick for s in new] == [2, 3, 4, 5, 6]
    assert [a.tick for a in p.applied[n_applied:]] == [1, 2, 3, 4, 5]
    np.testing.assert_allclose([s.t_s for s in new], np.arange(2, 7) * PUBLISH_DT_S, atol=1e-9)
    # Released at rest with every thruster off: free fall, z = z_0 - g t^2 / 2.
    g = -PROFILE.gravity_m_s2[2]
    t = new[-1].t_s
    assert _pos(new[-1])[2] == pytest.approx(R0_M[2] - 0.5 * g * t * t, abs=0.01)


def test_refused_commands_never_reach_the_physics_and_are_counted(make_peers, drop_scenario):
    p = make_peers(drop_scenario, "lockstep")
    assert p.reset(1).success
    p.wait_state(lambda s: s.phase == LanderState.PHASE_WAITING)
    nan_upper = [math.nan, 1000.0, 1000.0, 1000.0]
    p.command(0, nan_upper, [8000.0] * 4)
    p.spin_for(0.3)  # a refused command does not release the vehicle
    assert p.applied == []
    assert all(s.phase == LanderState.PHASE_WAITING and s.tick == 0 for s in p.states)
    assert p.statuses[-1].phase == LanderState.PHASE_WAITING
    refused = 1
    tick = 0
    while True:  # fly every thruster off, with a refused command before each valid one
        bad = [-1.0, 0.0, 0.0, 0.0] if tick % 2 else [0.0, math.inf, 0.0, 0.0]
        p.command(tick, [0.0] * 4, bad)
        p.command(tick, bad, [0.0] * 4)
        refused += 2
        p.command(tick)
        state = p.wait_state(lambda s, t=tick: s.tick == t + 1 and s.episode == 1)
        tick += 1
        if state.phase == LanderState.PHASE_ENDED:
            break
        assert tick < 600, "the drop never ended"
    assert p.graph.spin_until(lambda: len(p.applied) == tick, 2.0)
    p.spin_for(0.2)
    assert len(p.applied) == tick, "one applied thrust per valid command, none for refused ones"
    for a in p.applied:
        assert np.all(np.isfinite(a.upper_n)) and np.all(np.isfinite(a.lower_n))
        np.testing.assert_array_equal(np.concatenate([a.upper_n, a.lower_n]), 0.0)
    # The status is published on every change of phase; each shows the count so far.
    released = next(s for s in p.statuses if s.phase == LanderState.PHASE_FLYING)
    assert released.rejected_commands == 3  # the NaN one, and the two before the release
    status = p.late_status()[-1]
    assert status.phase == LanderState.PHASE_ENDED
    assert status.outcome != EpisodeStatus.OUTCOME_NONE, status.reason
    assert status.rejected_commands == refused
    assert status.stale_commands == 0
    assert status.fuel_used_kg == pytest.approx(0.0, abs=1e-12)
    # ended by the drop onto the ground (a 3 m fall: about 0.8 s), well before the timeout
    assert status.t_s < 0.8 + 0.5 + 1.0
    # the centre of mass falls less than its 3 m to the rest height before a foot touches
    free_fall_m_s = math.sqrt(2.0 * -PROFILE.gravity_m_s2[2] * 3.0)
    assert 0.5 * free_fall_m_s < status.touchdown_speed_m_s < free_fall_m_s


def test_free_running_fast_mode_publishes_clock_in_steps_of_one_tick(make_peers, drop_scenario):
    time_factor = 4.0
    # this fake controller sends no timing reports: the clock runs free of the controller
    p = make_peers(drop_scenario, "fast", time_factor=time_factor, fast_barrier=False)
    # one tick of simulation time per 1/(60 x time factor) s of a wall timer (the other timer,
    # far slower, looks at the controller's deadline)
    periods = sorted(t.timer_period_ns for t in p.sim.timers)
    assert periods[0] == pytest.approx(PUBLISH_DT_S / time_factor * 1e9, abs=1.0)
    assert periods[1:] == [round(DEADLINE_POLL_S * 1e9)]
    clock = collect(p.peer, Clock, topics.CLOCK.name)
    assert p.graph.spin_until(lambda: p.peer.count_publishers(topics.CLOCK.name) > 0)
    assert p.reset(1).success
    p.wait_state(lambda s: s.phase == LanderState.PHASE_WAITING)
    cmd = p.command(0, [0.0] * 4, [CLIP.min_on_n] * 4)  # one command, then silence
    assert p.graph.spin_until(lambda: len(clock) > 30, 10.0), "fewer than 30 /clock messages"
    stamps = np.array([time_s(c.clock) for c in clock])
    np.testing.assert_allclose(np.diff(stamps), PUBLISH_DT_S, atol=2e-9)
    # States carry the simulation time of /clock in their header.
    clock_ns = {c.clock.sec * 10**9 + c.clock.nanosec for c in clock}
    flying = [s for s in p.states if s.phase != LanderState.PHASE_WAITING]
    assert flying
    assert all(s.header.stamp.sec * 10**9 + s.header.stamp.nanosec in clock_ns for s in flying)

    # The single command is held for command_timeout_s of simulation time, then all off (stale).
    assert p.graph.spin_until(lambda: any(s.phase == LanderState.PHASE_ENDED for s in p.states))
    p.spin_for(0.1)
    fresh = [a for a in p.applied if not a.stale]
    stale = [a for a in p.applied if a.stale]
    limit = COMMAND_TIMEOUT_S / PUBLISH_DT_S  # 30 ticks
    assert all(a.command_tick == cmd.tick and a.lower_n[0] > 0 for a in fresh)
    assert all(a.tick <= limit for a in fresh) and all(a.tick >= limit for a in stale)
    assert len(fresh) >= limit and stale
    assert all(a.command_tick == 0 and not any(a.lower_n) and not any(a.upper_n) for a in stale)
    status = p.late_status()[-1]
    assert status.phase == LanderState.PHASE_ENDED
    assert status.stale_commands == len(stale)


def test_realtime_mode_has_no_clock(make_peers, drop_scenario):
    p = make_peers(drop_scenario, "realtime")
    p.spin_for(0.3)
    assert p.peer.count_publishers(topics.CLOCK.name) == 0


def test_reset_with_the_current_episode_number_is_refused(make_peers, drop_scenario):
    p = make_peers(drop_scenario, "lockstep")
    assert p.reset(1).success
    p.wait_state(lambda s: s.phase == LanderState.PHASE_WAITING)
    p.command(0)
    p.wait_state(lambda s: s.tick == 1)
    n_states = len(p.states)
    again = p.reset(1)
    assert not again.success
    assert "1" in again.message and "current" in again.message
    p.spin_for(0.3)
    assert len(p.states) == n_states, "a refused reset must not touch the running episode"
    p.command(1)  # the episode goes on from where it was
    assert p.wait_state(lambda s: s.tick == 2).phase == LanderState.PHASE_FLYING
    # A new number starts a new episode, held at r_0 again.
    assert p.reset(2).success
    held = p.wait_state(lambda s: s.episode == 2)
    assert (held.tick, held.phase) == (0, LanderState.PHASE_WAITING)
    np.testing.assert_allclose(_pos(held), R0_M, atol=1e-6)
    assert p.late_status()[-1].episode == 2


def test_an_oversize_command_is_clipped_counted_and_the_count_reaches_the_status(
    make_peers, drop_scenario
):
    p = make_peers(drop_scenario, "lockstep")
    assert p.reset(1).success
    p.wait_state(lambda s: s.phase == LanderState.PHASE_WAITING)
    p.command(0, [1.0e12, 0.0, 0.0, 0.0], [CLIP.max_n] * 4)  # one far above max_n
    p.wait_state(lambda s: s.tick == 1)
    assert p.graph.spin_until(lambda: p.applied, 2.0)
    np.testing.assert_allclose(p.applied[0].upper_n, [CLIP.max_n, 0.0, 0.0, 0.0], rtol=1e-12)
    p.command(1, [CLIP.max_n] * 4, [CLIP.max_n * (1 + 1e-9)] * 4)  # at the limit: not oversize
    p.wait_state(lambda s: s.tick == 2)
    p.command(2, [0.0] * 4, [0.0, 2.0 * CLIP.max_n, 0.0, 0.0])  # oversize again
    p.wait_state(lambda s: s.tick == 3)
    tick = 3
    while True:  # then every thruster off until the drop ends the episode
        p.command(tick)
        state = p.wait_state(lambda s, t=tick: s.tick == t + 1)
        tick += 1
        if state.phase == LanderState.PHASE_ENDED:
            break
        assert tick < 600, "the drop never ended"
    status = p.late_status()[-1]
    assert status.phase == LanderState.PHASE_ENDED
    assert (status.oversize_commands, status.rejected_commands) == (2, 0)
    assert p.reset(2).success  # a new episode counts from zero
    assert p.late_status()[-1].oversize_commands == 0


@pytest.fixture
def bad_scenarios(tmp_path, drop_scenario):
    good = open(drop_scenario).read()
    cases = {
        "non-utf8": b"name: x\n\xff\xfe\n",
        "a list": b"[1, 2]\n",
        "episode a list": good.replace("episode:\n", "episode: [1, 2]\nx_episode:\n").encode(),
        "too large": good.encode() + b"#" * (1 << 20),
        "deep": b"wind: " + b"[" * 500 + b"]" * 500 + b"\n",
        "alias bomb": (
            b"a0: &a0 [x, x, x, x, x, x, x, x, x]\n"
            + b"".join(
                f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 9)}]\n".encode() for i in range(1, 9)
            )
            + b"name: *a8\n"
        ),
    }
    out = {}
    for label, content in cases.items():
        path = tmp_path / f"bad_{label.replace(' ', '_')}.yaml"
        path.write_bytes(content)
        out[label] = str(path)
    out["a folder"] = str(tmp_path)
    out["missing"] = str(tmp_path / "missing.yaml")
    out["a name too long"] = "s" * 5000
    return out


def test_a_reset_to_a_scenario_no_loader_reads_is_refused_and_changes_nothing(
    make_peers, drop_scenario, bad_scenarios
):
    p = make_peers(drop_scenario, "lockstep")
    assert p.reset(1).success
    p.wait_state(lambda s: s.phase == LanderState.PHASE_WAITING)
    for number, (label, path) in enumerate(bad_scenarios.items(), start=2):
        resp = call(p.graph, p.reset_client, ResetEpisode.Request(episode=number, scenario=path))
        assert not resp.success, label
        assert resp.message and len(resp.message) < 1500, (label, resp.message[:300])
    assert p.sim.episode == 1 and p.sim.scenario.name == "drop"
    # the node keeps serving, with the plant it had: a good reset holds the vehicle at r_0
    resp = call(p.graph, p.reset_client, ResetEpisode.Request(episode=50, scenario=drop_scenario))
    assert resp.success, resp.message
    held = p.wait_state(lambda s: s.episode == 50 and s.phase == LanderState.PHASE_WAITING)
    np.testing.assert_allclose(_pos(held), R0_M, atol=1e-6)


def test_a_simulator_with_a_run_token_refuses_a_reset_without_it(make_peers, drop_scenario):
    from lander_msgs_py import rosenv

    p = make_peers(drop_scenario, "lockstep", **{rosenv.RUN_TOKEN_PARAMETER: "this-run"})
    for given, why in (("", "missing"), ("another-run", "not this run's token")):
        request = ResetEpisode.Request(episode=1, run_token=given)
        resp = call(p.graph, p.reset_client, request)
        assert not resp.success and resp.message.startswith(f"run_token: {why}")
    p.spin_for(0.2)
    assert p.states == [], "a refused reset must not start an episode"
    request = ResetEpisode.Request(episode=1, run_token="this-run")
    assert call(p.graph, p.reset_client, request).success
    p.wait_state(lambda s: s.episode == 1 and s.phase == LanderState.PHASE_WAITING)
    # a stray's reset cannot end the running episode
    p.command(0)
    p.wait_state(lambda s: s.tick == 1)
    stray = call(p.graph, p.reset_client, ResetEpisode.Request(episode=2, run_token="x"))
    assert not stray.success
    assert p.sim.episode == 1 and p.sim.phase != LanderState.PHASE_ENDED


# --- fast mode: the clock waits for the controller ---------------------------------------------


class SlowController:
    """A fake controller that takes ``work_s`` of wall time per control tick: at most one
    /clock message is handled per period of a wall timer (older ones are dropped, as a late
    timer drops ticks). It answers each handled clock with a command from the latest state and
    a timing report, and the first state of an episode with a STATE report; a clock whose state
    (that of the simulator tick before it) has not arrived waits for it, as the control node
    does."""

    TICK_NS = 10**9 // 60  # a 60 Hz controller; the simulator merges it with its own tick

    def __init__(self, p: SimPeers, work_s: float) -> None:
        from lander_msgs.msg import ControlTiming

        self.msg_type = ControlTiming
        self.node = p.graph.node("slow_control")
        self.cmd_pub = topics.publisher(self.node, topics.COMMAND)
        self.timing_pub = topics.publisher(self.node, topics.TIMING)
        self.node.create_subscription(Clock, topics.CLOCK.name, self._on_clock, 10)
        topics.subscription(self.node, topics.STATE, self._on_state)
        self.node.create_timer(work_s, self._work)
        self.pending_ns: int | None = None
        self.state: LanderState | None = None
        self.handled_ns = 0
        self.tick = 0
        self.episode = 0
        self.silent = False
        self.commands: dict[int, ThrustCommand] = {}

    def _on_clock(self, msg: Clock) -> None:
        self.pending_ns = msg.clock.sec * 10**9 + msg.clock.nanosec

    def _on_state(self, msg: LanderState) -> None:
        self.state = msg
        if msg.episode != self.episode:
            self.episode, self.tick = msg.episode, 0
            self._report(self.msg_type.EVENT_STATE)

    def _state_due(self, now_ns: int) -> bool:
        s = self.state
        if s is None or s.phase == LanderState.PHASE_ENDED:
            return False
        stamp_ns = s.header.stamp.sec * 10**9 + s.header.stamp.nanosec
        expected_ns = expected_state_ns(now_ns, 60)
        return expected_state_ns(expected_ns, 60) <= stamp_ns < expected_ns

    def _work(self) -> None:
        if self.pending_ns is None or self.silent or self._state_due(self.pending_ns):
            return
        now_ns, self.pending_ns = self.pending_ns, None
        s = self.state
        if s is not None and s.phase != LanderState.PHASE_ENDED:
            self.tick += 1
            cmd = ThrustCommand(episode=s.episode, tick=self.tick, state_tick=s.tick)
            self.cmd_pub.publish(cmd)
            self.commands[self.tick] = cmd
        self.handled_ns = now_ns
        self._report(self.msg_type.EVENT_TIMER)

    def _report(self, event: int) -> None:
        from builtin_interfaces.msg import Time

        out = self.msg_type(event=event, mode="fast", command_tick=self.tick)
        if self.state is not None:
            out.episode, out.state_tick = self.state.episode, self.state.tick
        out.handled_until = Time(sec=self.handled_ns // 10**9, nanosec=self.handled_ns % 10**9)
        due = self.handled_ns + self.TICK_NS
        out.next_due = Time(sec=due // 10**9, nanosec=due % 10**9)
        self.timing_pub.publish(out)

    def ages(self, applied: list[AppliedThrust]) -> list[int]:
        flown = [a for a in applied if a.command_tick]
        return [a.tick - self.commands[a.command_tick].state_tick for a in flown]


def _fast_peers(make_peers, drop_scenario, **extra) -> tuple[SimPeers, SlowController]:
    p = make_peers(drop_scenario, "fast", time_factor=50.0, **extra)
    slow = SlowController(p, work_s=0.02)
    assert p.graph.spin_until(
        lambda: (
            slow.timing_pub.get_subscription_count() > 0
            and slow.cmd_pub.get_subscription_count() > 0
            and slow.node.count_publishers(topics.CLOCK.name) > 0
        )
    ), "sim_node never connected to the slow controller"
    return p, slow


def test_fast_mode_waits_for_a_slow_controller_instead_of_flying_old_commands(
    make_peers, drop_scenario
):
    p, slow = _fast_peers(make_peers, drop_scenario)
    assert p.reset(1).success
    assert p.graph.spin_until(lambda: any(s.phase == LanderState.PHASE_ENDED for s in p.states), 60)
    p.spin_for(0.2)
    ages = slow.ages(p.applied)
    # the controller is about 60 times slower than the clock's rate: every step still flew the
    # command of the state just before it, because the clock waited for it
    assert len(ages) >= 30 and set(ages) == {0}
    assert not any(a.stale for a in p.applied)
    status = p.late_status()[-1]
    assert status.phase == LanderState.PHASE_ENDED and status.clock_deadline_misses == 0


def test_free_running_fast_mode_flies_the_slow_controller_s_commands_late(
    make_peers, drop_scenario
):
    p, slow = _fast_peers(make_peers, drop_scenario, fast_barrier=False)
    assert p.reset(1).success
    assert p.graph.spin_until(lambda: any(s.phase == LanderState.PHASE_ENDED for s in p.states), 60)
    p.spin_for(0.2)
    ages = slow.ages(p.applied)
    stale = sum(a.stale for a in p.applied)
    assert stale > 0 or max(ages) >= 5, f"ages {sorted(set(ages))}, {stale} stale ticks"


def test_a_silent_controller_lets_the_clock_move_only_at_the_deadline_and_it_is_counted(
    make_peers, drop_scenario
):
    p, slow = _fast_peers(make_peers, drop_scenario, barrier_deadline_s=0.8)
    clock = collect(p.peer, Clock, topics.CLOCK.name)
    assert p.reset(1).success
    assert p.graph.spin_until(lambda: any(s.tick >= 3 for s in p.states), 20)
    slow.silent = True
    p.spin_for(0.15)  # whatever was in flight settles
    n_clock, n_states = len(clock), len(p.states)
    p.spin_for(0.35)
    # within the deadline the clock waits for the tick that was due
    assert len(clock) == n_clock and len(p.states) == n_states
    p.spin_for(1.0)
    # at the deadline it moves on, counted; a controller that sent nothing during the whole
    # wait is then taken as gone and not waited for until it reports again
    assert len(clock) > n_clock
    slow.silent = False
    assert p.graph.spin_until(lambda: any(s.phase == LanderState.PHASE_ENDED for s in p.states), 60)
    p.spin_for(0.2)
    status = p.late_status()[-1]
    assert status.clock_deadline_misses >= 1
    assert len(p.states) > n_states


# --- ends from outside, the release rule, faults inside the graph ------------------------------


def _ended(p: SimPeers, episode: int) -> EpisodeStatus:
    assert p.graph.spin_until(
        lambda: any(
            s.episode == episode and s.phase == LanderState.PHASE_ENDED for s in p.statuses
        ),
        5.0,
    ), f"episode {episode} never ended: {[(s.episode, s.phase) for s in p.statuses]}"
    return next(
        s for s in p.statuses if s.episode == episode and s.phase == LanderState.PHASE_ENDED
    )


def test_a_reset_during_flight_ends_the_episode_aborted_with_the_reason(make_peers, drop_scenario):
    p = make_peers(drop_scenario, "lockstep")
    assert p.reset(1).success
    p.wait_state(lambda s: s.phase == LanderState.PHASE_WAITING)
    for tick in range(3):
        p.command(tick)
        p.wait_state(lambda s, tick=tick: s.tick == tick + 1)
    assert p.reset(2).success
    status = _ended(p, 1)
    assert status.outcome == EpisodeStatus.OUTCOME_ABORTED
    assert status.reason == "reset into episode 2 before this one ended"
    assert status.t_s == pytest.approx(3 * PUBLISH_DT_S, abs=1e-9)
    last = [s for s in p.states if s.episode == 1][-1]
    assert last.phase == LanderState.PHASE_ENDED


def test_an_abort_request_ends_a_waiting_episode_not_flown_and_a_flying_one_aborted(
    make_peers, drop_scenario
):
    p = make_peers(drop_scenario, "lockstep")
    assert p.reset(1).success
    p.wait_state(lambda s: s.phase == LanderState.PHASE_WAITING)
    stop = ResetEpisode.Request(episode=1, abort_reason="controller stopped")
    assert call(p.graph, p.reset_client, stop).success
    status = _ended(p, 1)
    assert (status.outcome, status.reason) == (
        EpisodeStatus.OUTCOME_NOT_FLOWN,
        "controller stopped",
    )
    assert p.reset(2).success
    p.wait_state(lambda s: s.episode == 2 and s.phase == LanderState.PHASE_WAITING)
    p.command(0, episode=2)
    p.wait_state(lambda s: s.episode == 2 and s.tick == 1)
    wrong = ResetEpisode.Request(episode=1, abort_reason="not the current one")
    assert not call(p.graph, p.reset_client, wrong).success
    stop = ResetEpisode.Request(episode=2, abort_reason="interrupted by SIGINT")
    assert call(p.graph, p.reset_client, stop).success
    status = _ended(p, 2)
    assert (status.outcome, status.reason) == (
        EpisodeStatus.OUTCOME_ABORTED,
        "interrupted by SIGINT",
    )


@pytest.mark.parametrize(
    "status, words",
    [(2, "guidance infeasible: no landing"), (1, "episode.fly_min_landing_error: false")],
)
def test_a_plan_the_scenario_does_not_fly_never_releases_the_vehicle(
    make_peers, drop_scenario, status, words
):
    p = make_peers(drop_scenario, "lockstep")
    assert p.reset(1).success
    p.wait_state(lambda s: s.phase == LanderState.PHASE_WAITING)
    msg = ThrustCommand(episode=1, tick=1, state_tick=0, guidance_status=status)
    msg.guidance_message = "no landing" if status == 2 else "closest landing 2300 m away"
    msg.upper_n = np.zeros(4)
    msg.lower_n = np.zeros(4)
    p.cmd_pub.publish(msg)
    ended = _ended(p, 1)
    assert ended.outcome == EpisodeStatus.OUTCOME_NOT_FLOWN and words in ended.reason
    assert ended.guidance_status == status
    p.spin_for(0.3)
    assert p.applied == []  # nothing reached the physics
    assert {s.tick for s in p.states} == {0}
    assert {s.phase for s in p.states} == {LanderState.PHASE_WAITING, LanderState.PHASE_ENDED}


def test_no_command_in_flight_for_command_loss_s_ends_the_episode_commands_lost(
    tmp_path, make_peers
):
    scenario = tmp_path / "high.yaml"  # high enough not to land within the loss time
    data = {
        "name": "high",
        "description": "released at rest 60 m above its target",
        "wind": "wind1",
        "initial": {"position_m": (TARGET_M + [0, 0, 60.0]).tolist(), "velocity_m_s": [0, 0, 0]},
        "target": {"position_m": TARGET_M.tolist(), "velocity_m_s": [0.0, 0.0, 0.0]},
        "constraints": {"max_propellant_fraction": 0.7},
    }
    scenario.write_text(yaml.safe_dump(data))
    p = make_peers(str(scenario), "realtime", command_loss_s=0.4)
    assert p.reset(1).success
    p.wait_state(lambda s: s.phase == LanderState.PHASE_WAITING)
    p.command(0)
    status = _ended_within(p, 1, 10.0)
    assert status.outcome == EpisodeStatus.OUTCOME_COMMANDS_LOST, status.reason
    assert status.reason.startswith("no command from the controller for ")
    silent_ms = float(status.reason.split(" for ")[1].split(" ms")[0])
    # checked once per tick: the first tick past 400 ms (printed in whole ms)
    assert 400.0 < silent_ms <= math.ceil(400.0 + 1e3 * PUBLISH_DT_S)
    assert status.stale_commands == 0  # ended before the command timeout (0.5 s) cut the thrust


def _ended_within(p: SimPeers, episode: int, timeout_s: float) -> EpisodeStatus:
    assert p.graph.spin_until(
        lambda: any(
            s.episode == episode and s.phase == LanderState.PHASE_ENDED for s in p.statuses
        ),
        timeout_s,
    ), "never ended"
    return _ended(p, episode)


def test_lockstep_faults_drop_every_command_and_freeze_the_state_for_their_window(
    make_peers, drop_scenario
):
    p = make_peers(drop_scenario, "lockstep", faults="drop-commands:1;freeze-state:100ms@50ms")
    assert p.reset(1).success
    p.wait_state(lambda s: s.phase == LanderState.PHASE_WAITING)
    for tick in range(12):
        p.command(tick)
        p.wait_state(lambda s, tick=tick: s.tick == tick + 1)
    stop = ResetEpisode.Request(episode=1, abort_reason="done")
    assert call(p.graph, p.reset_client, stop).success
    status = _ended(p, 1)  # the counts are published with the end
    assert status.faults == "drop-commands:1;freeze-state:100ms@50ms"
    assert status.dropped_commands == 11  # every command after the one that released the vehicle
    flying = [s for s in p.states if s.phase == LanderState.PHASE_FLYING]
    t = np.array([s.t_s for s in flying])
    frozen = (t >= 0.05 - 1e-9) & (t < 0.15 - 1e-9)
    assert status.frozen_states == int(frozen.sum()) == 6  # ticks 3-8 at 60 Hz
    before = [s for s, f in zip(flying, frozen, strict=True) if not f and s.t_s < 0.05][-1]
    for s, f in zip(flying, frozen, strict=True):
        if f:  # the values of the last state before the freeze, at the tick's own time
            np.testing.assert_array_equal(_pos(s), _pos(before))
            assert s.velocity.z == before.velocity.z
    after = [s for s, f in zip(flying, frozen, strict=True) if not f and s.t_s > 0.15]
    assert after and after[0].velocity.z < before.velocity.z  # falling on again, thrust off
