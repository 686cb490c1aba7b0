"""The recorder node in-process: a fake peer publishes known messages, both readers read them."""

from __future__ import annotations

import time
from collections import Counter

import numpy as np
import pytest
import rclpy
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from numpy.testing import assert_allclose
from rclpy.context import Context
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rosbags.highlevel import AnyReader

from lander_analysis.mcap_record import parse_qos_yaml
from lander_analysis.recorder_node import RecorderNode
from lander_msgs_py import topics

pytestmark = pytest.mark.node

N = 40


@pytest.fixture
def context():
    ctx = Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)


def spin_until(executor, condition, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        executor.spin_once(timeout_sec=0.02)
    return condition()


class FakeLander:
    """Publishes the lander topics with the QoS of the real graph."""

    def __init__(self, context) -> None:
        self.node = rclpy.create_node("fake_lander", context=context)
        self.pubs = {t.name: topics.publisher(self.node, t) for t in topics.ALL_TOPICS}

    def path(self):
        from lander_core.types import GuidancePath
        from lander_msgs_py.convert import path_to_msg

        t = np.linspace(0.0, 13.0, 27)
        pos = np.stack([40.0 - 3 * t, 40.0 - 3 * t, 60.0 - 4.5 * t], axis=1)
        path = GuidancePath(
            t_s=t,
            pos_world_m=pos,
            vel_world_m_s=np.gradient(pos, axis=0),
            accel_thrust_m_s2=np.zeros((27, 3)),
            mass_kg=2427.6 - 5 * t,
            sigma_m_s2=np.full(27, 9.81),
            fuel_kg=65.0,
            message="test path",
        )
        return path_to_msg(path)

    def status(self, phase: int, outcome: int):
        from lander_msgs_py.convert import status_to_msg

        return status_to_msg(
            episode=1,
            phase=phase,
            outcome=outcome,
            reason=f"phase {phase}",
            t_s=1.0,
            tick=60,
            touchdown_speed_m_s=0.5,
            miss_distance_m=0.25,
            miss_horizontal_m=0.2,
            fuel_used_kg=12.5,
            stale_commands=0,
            rejected_commands=0,
        )

    def publish_step(self, i: int) -> None:
        from rosgraph_msgs.msg import Clock

        from lander_core.types import FlightPhase, ThrustCommand, VehicleState
        from lander_msgs_py.convert import applied_to_msg, command_to_msg, state_to_msg, time_msg

        state = VehicleState(
            t_s=i / 60.0,
            tick=i,
            pos_world_m=np.array([1.0 * i, -2.0, 60.0 - 0.5 * i]),
            vel_world_m_s=np.array([0.1, 0.0, -3.0]),
            q_world_body=np.array([0.0, 0, 0, 1]),
            omega_world_rad_s=np.zeros(3),
            mass_kg=2400.0 - i,
            com_body_m=np.zeros(3),
            phase=FlightPhase.FLYING,
        )
        self.pubs[topics.STATE.name].publish(state_to_msg(state, episode=1, propellant_kg=1600.0))
        cmd = ThrustCommand(
            upper_n=np.array([0.0, 1.0, 2.0, 3.0]),
            lower_n=np.full(4, 5000.0 + i),
            tick=i + 1,
            state_tick=i,
            residual_q_n=0.5 * i,
            t_ref_s=i / 60.0,
            t_s=i / 60.0,
        )
        self.pubs[topics.COMMAND.name].publish(command_to_msg(cmd, episode=1))
        self.pubs[topics.APPLIED.name].publish(
            applied_to_msg(
                np.zeros(4),
                np.full(4, 5000.0 + i),
                t_s=i / 60.0,
                tick=i,
                episode=1,
                command_tick=i + 1,
                stale=False,
                mass_flow_kg_s=30.0,
            )
        )
        self.pubs[topics.CLOCK.name].publish(Clock(clock=time_msg(i / 60.0)))


def test_recorder_writes_what_was_published(context, tmp_path):
    out = tmp_path / "run.mcap"
    fake = FakeLander(context)
    # latched data published before the recorder exists must still be recorded
    fake.pubs[topics.PATH.name].publish(fake.path())
    fake.pubs[topics.STATUS.name].publish(fake.status(1, 0))
    recorder = RecorderNode(
        context=context,
        parameter_overrides=[
            Parameter("output_path", value=str(out)),
            Parameter(
                "wait_for",
                value=list(topics.names(topics.ALL_TOPICS)),
            ),
            Parameter("chunk_size_bytes", value=4096),
        ],
    )
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(fake.node)
    executor.add_node(recorder)
    try:
        assert spin_until(executor, lambda: recorder.ready, 30.0), "recorder never got ready"
        assert spin_until(
            executor, lambda: all(p.get_subscription_count() > 0 for p in fake.pubs.values()), 30.0
        )
        assert spin_until(executor, lambda: recorder.writer.message_count == 2, 10.0)
        for i in range(N):
            fake.publish_step(i)
            expected = 2 + 4 * (i + 1)
            assert spin_until(executor, lambda e=expected: recorder.writer.message_count >= e, 10.0)
        fake.pubs[topics.STATUS.name].publish(fake.status(4, 1))
        assert spin_until(executor, lambda: recorder.writer.message_count == 3 + 4 * N, 10.0)
    finally:
        recorder.close_recording()
        executor.shutdown()
        recorder.destroy_node()
        fake.node.destroy_node()

    # mcap-ros2-support
    with open(out, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        decoded = [(m.channel.topic, m.decoded_message) for m in reader.iter_decoded_messages()]
    assert summary.statistics.message_count == 3 + 4 * N
    counts = Counter(topic for topic, _ in decoded)
    assert counts == {
        topics.STATE.name: N,
        topics.COMMAND.name: N,
        topics.APPLIED.name: N,
        topics.CLOCK.name: N,
        topics.PATH.name: 1,
        topics.STATUS.name: 2,
    }
    states = [m for topic, m in decoded if topic == topics.STATE.name]
    assert [s.tick for s in states] == list(range(N))
    assert_allclose([s.position.x for s in states], np.arange(N, dtype=float))
    assert_allclose([s.mass_kg for s in states], 2400.0 - np.arange(N))
    cmds = [m for topic, m in decoded if topic == topics.COMMAND.name]
    assert_allclose([c.residual_q_n for c in cmds], 0.5 * np.arange(N))
    path = next(m for topic, m in decoded if topic == topics.PATH.name)
    assert len(path.position_m) == 81 and path.message == "test path"
    assert [m.outcome for topic, m in decoded if topic == topics.STATUS.name] == [0, 1]
    qos = {
        c.topic: parse_qos_yaml(c.metadata["offered_qos_profiles"])
        for c in summary.channels.values()
    }
    assert qos[topics.PATH.name][0].durability == "transient_local"
    assert qos[topics.STATE.name][0].durability == "volatile"
    assert qos[topics.STATE.name][0].reliability == "reliable"

    # rosbags, straight from the single .mcap file
    with AnyReader([out]) as bag:
        assert bag.message_count == 3 + 4 * N
        by_topic: dict[str, list] = {}
        for conn, _, raw in bag.messages():
            by_topic.setdefault(conn.topic, []).append(bag.deserialize(raw, conn.msgtype))
        conn = next(c for c in bag.connections if c.topic == topics.PATH.name)
        assert conn.ext.offered_qos_profiles[0].durability.name == "TRANSIENT_LOCAL"
    assert [m.tick for m in by_topic[topics.APPLIED.name]] == list(range(N))
    assert [m.command_tick for m in by_topic[topics.APPLIED.name]] == list(range(1, N + 1))
    assert_allclose([m.lower_n[0] for m in by_topic[topics.APPLIED.name]], 5000.0 + np.arange(N))
    assert [m.clock.nanosec for m in by_topic[topics.CLOCK.name]][:3] == [0, 16_666_667, 33_333_333]
    assert by_topic[topics.PATH.name][0].fuel_kg == 65.0


def test_recorder_writes_what_it_received_but_had_not_taken_when_stopped(context, tmp_path):
    """A signal ends the spin with messages received and not yet taken (an episode's last
    state): closing the recording takes them, with the context already shut down."""
    out = tmp_path / "run.mcap"
    fake = FakeLander(context)
    recorder = RecorderNode(
        context=context,
        parameter_overrides=[
            Parameter("output_path", value=str(out)),
            Parameter("topics", value=[topics.STATE.name]),
            Parameter("wait_for", value=[topics.STATE.name]),
        ],
    )
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(fake.node)
    executor.add_node(recorder)
    state_pub = fake.pubs[topics.STATE.name]
    try:
        assert spin_until(executor, lambda: recorder.ready, 30.0), "recorder never got ready"
        for i in range(N):  # received by the recorder's reader, never spun: not taken
            fake.publish_step(i)
        assert state_pub.wait_for_all_acked(Duration(seconds=10.0)), "the reader did not ack"
        assert recorder.writer.message_count == 0
        executor.shutdown()
        rclpy.try_shutdown(context=context)  # what the signal handler does
        recorder.close_recording()
    finally:
        recorder.destroy_node()
        fake.node.destroy_node()
    with open(out, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        ticks = [m.decoded_message.tick for m in reader.iter_decoded_messages()]
    assert ticks == list(range(N))


def test_recorder_rejects_a_missing_output_path(context):
    with pytest.raises(ValueError, match="output_path"):
        RecorderNode(context=context)


def test_recorder_defaults_to_the_graphs_topics(context, tmp_path):
    recorder = RecorderNode(
        context=context, parameter_overrides=[Parameter("output_path", value=str(tmp_path / "x"))]
    )
    try:
        assert recorder.get_parameter("topics").value == list(topics.names(topics.ALL_TOPICS))
        assert recorder.config.topics == topics.names(topics.ALL_TOPICS)
        assert recorder.config.wait_for == topics.names(topics.LANDER_TOPICS)
    finally:
        recorder.destroy_node()
    with open(tmp_path / "x", "rb") as f:  # destroying the node finished the file
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics.message_count == 0
