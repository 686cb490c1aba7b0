"""The recorder as a process: readiness on stdout, a clean finish on SIGINT, and a SIGKILL that
leaves every complete chunk readable, and a file ``recover`` makes whole for every reader."""

from __future__ import annotations

import queue
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import SeekingReader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader

from lander_analysis.recorder_node import READY_LINE
from lander_analysis.recording import read_raw, read_recording
from lander_analysis.recover import default_output, recover
from lander_msgs_py import topics

pytestmark = pytest.mark.graph

PUBLISHER = textwrap.dedent(
    """
    import numpy as np, rclpy
    from lander_core.types import GuidancePath, ThrustCommand, VehicleState
    from lander_msgs_py import convert, topics
    rclpy.init()
    node = rclpy.create_node("fake_lander")
    pubs = {t.name: topics.publisher(node, t) for t in (topics.STATE, topics.COMMAND,
                                                         topics.APPLIED, topics.TIMING)}
    path_pub = topics.publisher(node, topics.PATH)
    status_pub = topics.publisher(node, topics.STATUS)
    t = np.linspace(0.0, 10.0, 11)
    path_pub.publish(convert.path_to_msg(GuidancePath(
        t_s=t, pos_world_m=np.stack([t, t, 100.0 - 10.0 * t], axis=1),
        vel_world_m_s=np.tile([1.0, 1.0, -10.0], (11, 1)), accel_thrust_m_s2=np.zeros((11, 3)),
        mass_kg=2400.0 - t, sigma_m_s2=np.ones(11), fuel_kg=10.0)))
    status_pub.publish(convert.status_to_msg(
        episode=1, phase=2, outcome=0, reason="", t_s=0.0, tick=0, touchdown_speed_m_s=0.0,
        miss_distance_m=0.0, miss_horizontal_m=0.0, fuel_used_kg=0.0, stale_commands=0,
        rejected_commands=0))
    tick = 0
    def step():
        global tick
        state = VehicleState(t_s=tick / 60.0, tick=tick, pos_world_m=np.array([0.0, 0, 100.0]),
                             vel_world_m_s=np.zeros(3), q_world_body=np.array([0.0, 0, 0, 1]),
                             omega_world_rad_s=np.zeros(3), mass_kg=2400.0,
                             com_body_m=np.zeros(3))
        pubs[topics.STATE.name].publish(convert.state_to_msg(state, episode=1))
        pubs[topics.COMMAND.name].publish(convert.command_to_msg(ThrustCommand(
            upper_n=np.zeros(4), lower_n=np.full(4, 6000.0), tick=tick + 1, state_tick=tick),
            episode=1))
        pubs[topics.APPLIED.name].publish(convert.applied_to_msg(
            np.zeros(4), np.full(4, 6000.0), t_s=tick / 60.0, tick=tick, episode=1,
            command_tick=tick + 1, stale=False, mass_flow_kg_s=36.0))
        tick += 1
    node.create_timer(1.0 / 240.0, step)
    try:
        rclpy.spin(node)
    except BaseException:
        pass
    """
)


def _lines(proc: subprocess.Popen) -> queue.Queue:
    out: queue.Queue = queue.Queue()

    def pump() -> None:
        for line in proc.stdout:
            out.put(line.rstrip("\n"))

    threading.Thread(target=pump, daemon=True).start()
    return out


def _wait_for_line(lines: queue.Queue, wanted: str, timeout_s: float) -> list[str]:
    seen: list[str] = []
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            line = lines.get(timeout=0.1)
        except queue.Empty:
            continue
        seen.append(line)
        if line.startswith(wanted):
            return seen
    raise AssertionError(f"no line {wanted!r} within {timeout_s} s; saw {seen}")


def _start(child_env, out: Path, *params: str):
    publisher = subprocess.Popen(
        [sys.executable, "-c", PUBLISHER],
        env=child_env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    recorder = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "lander_analysis.recorder_node",
            "--ros-args",
            "-p",
            f"output_path:={out}",
            *params,
        ],
        env=child_env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    return publisher, recorder


def _stop(*procs: subprocess.Popen) -> None:
    for proc in procs:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
    for proc in procs:
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)


@pytest.mark.parametrize("stop_signal", [signal.SIGINT, signal.SIGTERM], ids=["INT", "TERM"])
def test_recorder_process_announces_ready_and_finishes_on_a_signal(
    child_env, tmp_path, stop_signal
):
    out = tmp_path / "run.mcap"
    publisher, recorder = _start(child_env, out)
    try:
        lines = _lines(recorder)
        _wait_for_line(lines, READY_LINE, 60.0)
        time.sleep(1.0)  # let it record a second of 240 Hz traffic
        recorder.send_signal(stop_signal)
        closed = _wait_for_line(lines, "recorder: closed", 30.0)[-1]
        status = recorder.wait(timeout=30)
        assert status == 0, recorder.stderr.read()[-3000:]
    finally:
        _stop(recorder, publisher)
    n = int(closed.rsplit("(", 1)[1].split()[0])
    with open(out, "rb") as f:
        summary = SeekingReader(f).get_summary()
    assert summary is not None and summary.statistics.message_count == n
    # the rosbag2 reader of rosbags opens the single file through its summary
    with Reader(out) as bag:
        assert bag.message_count == n
        recorded = set(bag.topics)
    assert {topics.STATE.name, topics.PATH.name, topics.STATUS.name} <= recorded
    rec = read_recording(out)
    states = rec.episodes[1].states
    assert len(states) > 100  # about 240 per second
    assert np.all(np.diff(states.tick) > 0)
    assert rec.episodes[1].path is not None and rec.episodes[1].path.fuel_kg == 10.0


def test_a_killed_recorder_leaves_its_complete_chunks_readable_and_recoverable(child_env, tmp_path):
    out = tmp_path / "killed.mcap"
    publisher, recorder = _start(child_env, out, "-p", "chunk_size_bytes:=4096")
    try:
        lines = _lines(recorder)
        _wait_for_line(lines, READY_LINE, 60.0)
        deadline = time.monotonic() + 30.0
        while out.stat().st_size < 40_000 and time.monotonic() < deadline:
            time.sleep(0.05)
        recorder.kill()
        recorder.wait(timeout=10)
    finally:
        _stop(recorder, publisher)
    assert out.stat().st_size >= 40_000
    with open(out, "rb") as f:
        try:
            summary = SeekingReader(f).get_summary()
        except Exception:  # the footer is missing: that is the point
            summary = None
    assert summary is None
    raw = read_raw(out)
    assert not raw.complete
    counts = raw.message_counts
    assert counts.get(topics.STATE.name, 0) >= 20, counts
    rec = read_recording(out)
    ticks = rec.episodes[1].states.tick
    assert np.all(np.diff(ticks) > 0)
    # the stream holds the latched data recorded first, then the flight, with no torn message
    assert rec.episodes[1].path is not None
    assert np.all(rec.episodes[1].states.mass_kg == 2400.0)

    # recover: a complete file that the plain reader, mcap-ros2-support and rosbags open
    result = recover(out)
    fixed = default_output(out)
    assert not result.complete and result.messages == len(raw.messages)
    with open(fixed, "rb") as f:
        summary = SeekingReader(f).get_summary()
    assert summary is not None and summary.statistics.message_count == result.messages
    with open(fixed, "rb") as f:
        reader = SeekingReader(f, decoder_factories=[DecoderFactory()])
        decoded = [m for *_, m in reader.iter_decoded_messages(log_time_order=True)]
    assert len(decoded) == result.messages
    with Reader(fixed) as bag:
        assert bag.message_count == result.messages
        assert {topics.STATE.name, topics.PATH.name} <= set(bag.topics)
    again = read_recording(fixed)
    assert again.complete
    np.testing.assert_array_equal(again.episodes[1].states.tick, ticks)
