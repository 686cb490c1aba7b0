"""bringup/replay.py in-process: a recording republished reaches another node in the order and
with the spacing of its log time (the schedule), latched topics included."""

from __future__ import annotations

import importlib.util
import io
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from numpy.testing import assert_allclose
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message

from lander_analysis.mcap_record import McapRecordWriter, QosProfile
from lander_analysis.recording import read_raw
from lander_msgs_py import topics

pytestmark = pytest.mark.node

ROOT = Path(__file__).resolve().parents[2]
N = 30
SPACING_S = 0.02


def _load_replay():
    spec = importlib.util.spec_from_file_location("lander_replay", ROOT / "bringup" / "replay.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up while being defined
    spec.loader.exec_module(module)
    return module


def _recording(path: Path) -> Path:
    from lander_msgs.msg import GuidancePath, LanderState

    with McapRecordWriter(path) as w:
        w.add_channel(topics.STATE.name, topics.STATE.type_name, [QosProfile()])
        w.add_channel(
            topics.PATH.name,
            topics.PATH.type_name,
            [QosProfile(durability="transient_local", depth=1)],
        )
        path_msg = GuidancePath()
        path_msg.t_s = [0.0, 1.0]
        path_msg.mass_kg = [2000.0, 1990.0]
        path_msg.message = "replayed"
        w.write(topics.PATH.name, serialize_message(path_msg), 1_000_000_000)
        for i in range(N):
            m = LanderState()
            m.episode, m.tick, m.t_s = 1, i, i / 60.0
            m.position.z = 50.0 - i
            w.write(
                topics.STATE.name,
                serialize_message(m),
                1_000_000_000 + int((i + 1) * SPACING_S * 1e9),
            )
    return path


@pytest.fixture
def context():
    ctx = Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)


def test_replay_republishes_with_scaled_timing_and_latching(context, tmp_path):
    from lander_msgs.msg import GuidancePath, LanderState

    replay = _load_replay()
    raw = read_raw(_recording(tmp_path / "small.mcap"))
    receiver = rclpy.create_node("receiver", context=context)
    player = rclpy.create_node("replay", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(receiver)
    executor.add_node(player)
    got: list[tuple[float, LanderState]] = []
    receiver.create_subscription(
        LanderState,
        topics.STATE.name,
        lambda m: got.append((time.monotonic(), m)),
        QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE),
    )
    try:
        replayer = replay.Replayer(player, raw, rate=2.0)
        assert replayer.plans[topics.PATH.name].latched
        assert not replayer.plans[topics.STATE.name].latched
        # the schedule, in log time: the path first, then the states 20 ms apart, halved by rate 2
        plan = replayer.schedule()
        assert [item.topic for item in plan] == [topics.PATH.name] + [topics.STATE.name] * N
        assert [item.log_time_ns for item in plan] == sorted(item.log_time_ns for item in plan)
        assert_allclose([item.due_s for item in plan[1:]], (np.arange(N) + 1) * SPACING_S / 2.0)
        assert replayer.wait_for_subscribers(executor, 0.5) is False  # nobody on the path yet
        assert replayer.publishers[topics.STATE.name].get_subscription_count() == 1
        lines = io.StringIO()
        assert replayer.play(executor, progress=replay.Progress(N + 1, stream=lines)) == N + 1
        deadline = time.monotonic() + 5.0
        while len(got) < N and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.02)
        # in the scheduled order, every message once
        assert [m.tick for _, m in got] == list(range(N))
        assert_allclose([m.position.z for _, m in got], 50.0 - np.arange(N))
        # the progress line ends with the whole playback
        assert lines.getvalue().splitlines()[-1].endswith(f"{N + 1} / {N + 1} messages")

        # a subscriber that joins after the replay still gets the latched path
        late: list[GuidancePath] = []
        receiver.create_subscription(
            GuidancePath,
            topics.PATH.name,
            late.append,
            topics.PATH.qos(),
        )
        deadline = time.monotonic() + 10.0
        while not late and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.02)
        assert late and late[0].message == "replayed"
        assert_allclose(list(late[0].mass_kg), [2000.0, 1990.0])
    finally:
        executor.shutdown()
        receiver.destroy_node()
        player.destroy_node()


def test_replay_cli_reports_an_unreadable_file(tmp_path, capsys):
    replay = _load_replay()
    bad = tmp_path / "x.mcap"
    bad.write_bytes(b"not mcap")
    assert replay.main([str(bad)]) == 2
    assert "not an MCAP file" in capsys.readouterr().err
    assert replay.main([str(bad), "--rate", "0"]) == 2
