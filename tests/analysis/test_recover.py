"""``python -m lander_analysis recover``: a recording cut at any byte becomes a complete file that
the plain ``mcap`` reader, ``mcap-ros2-support`` and ``rosbags`` open, with every message the cut
file still held (no rclpy)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader
from synthetic_run import write_synthetic_run

from lander_analysis.recording import RecordingError, read_raw, read_recording
from lander_analysis.recover import default_output, recover
from lander_msgs_py import topics

pytestmark = pytest.mark.pure


@pytest.fixture(scope="module")
def run_file(tmp_path_factory) -> Path:
    return write_synthetic_run(
        tmp_path_factory.mktemp("run") / "synthetic.mcap", chunk_size_bytes=4096
    )


def _cut(source: Path, out: Path, fraction: float) -> Path:
    data = source.read_bytes()
    out.write_bytes(data[: int(len(data) * fraction)])
    return out


def _plain_summary(path: Path):
    with open(path, "rb") as f:
        return make_reader(f).get_summary()


def _plain_summary_or_error(path: Path):
    try:
        return _plain_summary(path)
    except Exception as exc:  # noqa: BLE001 - what the plain reader does with a cut file
        return exc


def _stream_keys(path: Path) -> list[tuple[str, int]]:
    """(topic, log time) of every message the project's reader finds in a file."""
    return [(m.topic, m.log_time_ns) for m in read_raw(path).messages]


@pytest.mark.parametrize("fraction", [0.31, 0.5, 0.77, 0.999])
def test_a_cut_file_is_recovered_with_every_message_it_still_holds(run_file, tmp_path, fraction):
    cut = _cut(run_file, tmp_path / "cut.mcap", fraction)
    plain = _plain_summary_or_error(cut)  # the plain reader has no summary to go by
    assert plain is None or isinstance(plain, Exception) or plain.statistics is None
    result = recover(cut)
    out = default_output(cut)
    assert result.output == out and out.name == "cut.recovered.mcap"
    assert not result.complete and result.stopped
    assert 0 < result.bytes_read <= cut.stat().st_size
    # the plain reader opens it through its summary: the same messages, counted
    summary = _plain_summary(out)
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == result.messages > 0
    assert sorted(_stream_keys(out)) == sorted(_stream_keys(cut))
    with open(out, "rb") as f:
        assert make_reader(f).get_header().profile == "ros2"
    # the plain reader reads every message in order, and decodes each from its schema
    with open(out, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        decoded = [m for *_, m in reader.iter_decoded_messages(log_time_order=True)]
    assert len(decoded) == result.messages
    with Reader(out) as bag:
        assert bag.message_count == result.messages
    # the analysis finds the same episodes in the cut file and in the recovered one
    before, after = read_recording(cut), read_recording(out)
    assert after.complete and not before.complete
    assert sorted(after.episodes) == sorted(before.episodes)
    for n in after.episodes:
        assert len(after.episodes[n].states) == len(before.episodes[n].states)


def test_a_complete_file_is_copied_whole(run_file, tmp_path):
    result = recover(run_file, tmp_path / "copy.mcap")
    assert result.complete and result.stopped == ""
    assert _plain_summary(tmp_path / "copy.mcap").statistics.message_count == (
        _plain_summary(run_file).statistics.message_count
    )
    assert result.channels == len(topics.LANDER_TOPICS)


def test_recover_refuses_what_is_not_a_recording(tmp_path):
    with pytest.raises(RecordingError, match="no such file"):
        recover(tmp_path / "missing.mcap")
    foreign = tmp_path / "foreign.mcap"
    foreign.write_bytes(b"not an mcap file at all")
    with pytest.raises(RecordingError, match="not an MCAP file"):
        recover(foreign)
    magic_only = tmp_path / "magic.mcap"
    magic_only.write_bytes(b"\x89MCAP0\r\n")
    with pytest.raises(RecordingError, match="no readable MCAP header"):
        recover(magic_only)
    assert not default_output(magic_only).exists()


def test_recover_never_overwrites_its_input(run_file, tmp_path):
    target = tmp_path / "run.mcap"
    target.write_bytes(run_file.read_bytes())
    with pytest.raises(RecordingError, match="must not be the recording itself"):
        recover(target, target)
    assert target.read_bytes() == run_file.read_bytes()


def test_recover_cli(run_file, tmp_path):
    cut = _cut(run_file, tmp_path / "cut.mcap", 0.6)
    out = tmp_path / "fixed.mcap"
    result = subprocess.run(
        [sys.executable, "-m", "lander_analysis", "recover", str(cut), "-o", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr
    assert "recovered" in result.stdout and "the source was cut" in result.stdout
    assert _plain_summary(out).statistics.message_count > 0
    missing = subprocess.run(
        [sys.executable, "-m", "lander_analysis", "recover", str(tmp_path / "none.mcap")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert missing.returncode == 2 and "no such file" in missing.stderr
