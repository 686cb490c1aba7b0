"""The writer, the reader and the report, end to end on a synthetic recording (no rclpy)."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from numpy.testing import assert_allclose
from rosbags.highlevel import AnyReader
from synthetic_run import (
    N_FLIGHT,
    PATH_A,
    PATH_B,
    POS_OFFSET,
    RATE_HZ,
    T_F_S,
    VEL_OFFSET,
    ctrl_tick,
    expected_sched,
    residual_q,
    roll_deg,
    write_synthetic_run,
)

from lander_analysis import mcap_record
from lander_analysis.recording import RecordingError, read_raw, read_recording
from lander_analysis.report import analyse_file, analyse_recording, main
from lander_msgs_py import topics

pytestmark = pytest.mark.pure

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def run_file(tmp_path_factory) -> Path:
    return write_synthetic_run(tmp_path_factory.mktemp("run") / "synthetic.mcap")


# --- writer ------------------------------------------------------------------------------------


def test_schema_carries_every_dependency_once():
    text = mcap_record.schema_text(topics.STATE.type_name)
    headers = [line for line in text.splitlines() if line.startswith("MSG: ")]
    assert headers == [
        "MSG: std_msgs/msg/Header",
        "MSG: builtin_interfaces/msg/Time",
        "MSG: geometry_msgs/msg/Point",
        "MSG: geometry_msgs/msg/Vector3",
        "MSG: geometry_msgs/msg/Quaternion",
    ]
    assert text.count(mcap_record.SCHEMA_SEPARATOR + "\n") == len(headers)
    assert text.startswith("# State of the lander")


def test_missing_definition_is_a_schema_error():
    with pytest.raises(mcap_record.SchemaError, match="no installed definition"):
        mcap_record.schema_text("lander_msgs/msg/NoSuchType")


def test_qos_yaml_round_trips_and_rosbags_reads_it():
    from rosbags.rosbag2.metadata import parse_qos

    profiles = [
        mcap_record.QosProfile(durability="transient_local", depth=1),
        mcap_record.QosProfile(reliability="best_effort", deadline_ns=1_500_000_000),
    ]
    text = mcap_record.qos_yaml(profiles)
    assert mcap_record.parse_qos_yaml(text) == profiles
    parsed = parse_qos(text)
    assert [q.durability.name for q in parsed] == ["TRANSIENT_LOCAL", "VOLATILE"]
    assert [q.reliability.name for q in parsed] == ["RELIABLE", "BEST_EFFORT"]
    assert (parsed[1].deadline.sec, parsed[1].deadline.nsec) == (1, 500_000_000)


def test_finished_file_has_profile_encodings_qos_and_statistics(run_file):
    with open(run_file, "rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.chunk_count > 5  # 16 KiB chunks
    assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
    assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
    by_topic = {c.topic: c for c in summary.channels.values()}
    path_qos = mcap_record.parse_qos_yaml(
        by_topic[topics.PATH.name].metadata["offered_qos_profiles"]
    )
    assert path_qos[0].latched and path_qos[0].depth == 1
    assert by_topic[topics.STATE.name].metadata["topic_type_hash"].startswith("RIHS01_")
    n_states = 2 * (5 + N_FLIGHT + 31)
    assert summary.statistics.channel_message_counts[by_topic[topics.STATE.name].id] == n_states


def test_both_readers_decode_the_synthetic_file(run_file):
    with open(run_file, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        states = [
            m.decoded_message for m in reader.iter_decoded_messages(topics=[topics.STATE.name])
        ]
    assert len(states) == 2 * (5 + N_FLIGHT + 31)
    flying = [m for m in states if m.episode == 1 and m.phase == 2]
    assert [m.tick for m in flying] == list(range(N_FLIGHT))
    assert flying[60].position.x == pytest.approx(12.0 - 2.0 * 1.0 + 0.3, abs=1e-12)
    with AnyReader([run_file]) as reader:
        conns = [c for c in reader.connections if c.topic == topics.COMMAND.name]
        cmds = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(conns)]
    assert cmds[0].tick == 1 and cmds[0].residual_q_n == residual_q(1)
    assert len(cmds) == 2 * (N_FLIGHT + 30 - 13)  # ticks 1..390 minus 13 repeats, per episode


def test_an_unfinished_file_is_readable_up_to_its_last_flushed_chunk(tmp_path):
    from mcap_ros2._dynamic import serialize_dynamic

    type_name = topics.APPLIED.type_name
    encode = serialize_dynamic(type_name, mcap_record.schema_text(type_name))[type_name]
    writer = mcap_record.McapRecordWriter(
        tmp_path / "cut.mcap", mcap_record.WriterConfig(chunk_size_bytes=2048)
    )
    writer.add_channel(topics.APPLIED.name, type_name, [mcap_record.QosProfile()])
    for k in range(500):
        writer.write(topics.APPLIED.name, encode({"episode": 1, "tick": k}), 1_000 + k)
    flushed = writer.chunk_count
    # no close(): copy what reached the file so far, as a killed process would leave it
    shutil.copy(tmp_path / "cut.mcap", tmp_path / "crashed.mcap")
    writer.close()
    raw = read_raw(tmp_path / "crashed.mcap")
    assert not raw.complete
    ticks = [m.log_time_ns - 1_000 for m in raw.messages]
    assert flushed >= 10
    assert 0 < len(ticks) < 500 and ticks == list(range(len(ticks)))
    assert read_raw(tmp_path / "cut.mcap").complete


# --- analysis ----------------------------------------------------------------------------------


def test_episodes_are_split_and_get_the_path_received_before_their_release(run_file):
    rec = read_recording(run_file)
    assert sorted(rec.episodes) == [1, 2]
    assert rec.complete
    assert_allclose(rec.episodes[1].path.pos_world_m[0], [12.0, -6.0, 30.0])
    assert_allclose(rec.episodes[2].path.pos_world_m[0], [0.0, 6.0, 36.0])
    assert rec.episodes[2].status.reason == "tilt 20 deg"


def expected_kdtree(p, t: np.ndarray) -> dict[str, float]:
    """The KD-tree RMSEs of a synthetic episode by hand. The path is a straight line at constant
    velocity v and the vehicle flies it on time, offset by d: its closest point on the line is
    the planned point of time t + (d . v) / |v|^2 (clamped to the path), which the controller's
    rule finds, except once the nearest node is the last one (that point within half a node
    spacing of t_f) or t_f has passed: then it holds the final point at rest."""
    t_foot = t + float(POS_OFFSET @ p.v) / float(p.v @ p.v)
    t_ref = np.clip(t_foot, 0.0, p.t_f)
    holding = (t >= p.t_f) | (t_foot > p.t_f - 0.5 * p.t_f / (p.n - 1))
    t_ref[holding] = p.t_f
    pos_err = p.pos(t) + POS_OFFSET - p.pos(t_ref)
    vel_err = np.where(holding[:, None], p.v + VEL_OFFSET, VEL_OFFSET)
    mass_err = (2000.0 - 12.0 * t) - p.mass(t_ref)
    return {
        "position": math.sqrt(np.mean(np.sum(pos_err**2, axis=1))),
        "velocity": math.sqrt(np.mean(np.sum(vel_err**2, axis=1))),
        "mass": math.sqrt(np.mean(mass_err**2)),
    }


def test_synthetic_recording_gives_the_numbers_built_into_it(run_file):
    reports = {r.episode: r for r in analyse_recording(run_file)}
    r1, r2 = reports[1], reports[2]
    t = np.arange(N_FLIGHT + 1) / RATE_HZ
    assert r1.landed and r1.outcome == "landed" and not r2.landed and r2.outcome == "tilt"
    assert r1.t_f_measured_s == pytest.approx(T_F_S, abs=1e-9)
    assert r1.t_f_guidance_s == pytest.approx(T_F_S)
    assert (r1.touchdown_speed_m_s, r1.miss_distance_m) == (0.8, 0.12)
    assert (r1.fuel_used_kg, r1.fuel_planned_kg) == (73.0, 60.0)
    for r in (r1, r2):
        assert r.rmse_position_m == pytest.approx(0.5, rel=1e-9)
        assert r.rmse_velocity_m_s == pytest.approx(0.2, rel=1e-9)
        assert r.rmse_mass_kg == pytest.approx(math.sqrt(np.mean((2.0 * t) ** 2)), rel=1e-9)
        assert r.rmse_mass_rate_kg_s == pytest.approx(2.0, rel=1e-6)
    for r, p in ((r1, PATH_A), (r2, PATH_B)):
        kd = expected_kdtree(p, t)
        assert r.rmse_position_m_kdtree == pytest.approx(kd["position"], rel=1e-9)
        assert r.rmse_position_m_kdtree < 0.5  # the projection removes the along-track part
        assert r.rmse_velocity_m_s_kdtree == pytest.approx(kd["velocity"], rel=1e-9)
        assert r.rmse_mass_kg_kdtree == pytest.approx(kd["mass"], rel=1e-9)
        assert r.rmse_mass_rate_kg_s_kdtree == pytest.approx(2.0, rel=1e-6)
    half = math.radians(2.0) / 2.0
    assert r1.rmse_attitude_deg == pytest.approx(2.0, rel=1e-9)
    assert r1.rmse_attitude == pytest.approx(2.0 * math.sin(half / 2.0), rel=1e-9)
    roll2 = np.array([roll_deg(2, x) for x in t])
    assert r2.rmse_attitude_deg == pytest.approx(math.sqrt(np.mean(roll2**2)), rel=1e-9)

    # Table 2 correlations on the sim ticks 0..N_FLIGHT, rebuilt here from the construction
    ticks = np.arange(N_FLIGHT + 1)
    sched = expected_sched(ticks)
    q_abs = np.array([math.nan if k == 0 else residual_q(ctrl_tick(k)) for k in ticks])
    dist2 = 2.0 * np.sin(np.radians(roll2) / 4.0)
    ok = np.isfinite(sched) & np.isfinite(q_abs)
    assert r2.pr_q_sched == pytest.approx(np.corrcoef(q_abs[ok], sched[ok])[0, 1], abs=1e-9)
    assert r2.pr_sched_attitude == pytest.approx(np.corrcoef(sched[ok], dist2[ok])[0, 1], abs=1e-9)
    ok = np.isfinite(q_abs)
    assert r2.pr_q_attitude == pytest.approx(np.corrcoef(q_abs[ok], dist2[ok])[0, 1], abs=1e-9)
    # constant attitude (episode 1) and a constant mass-rate ratio (1.2): undefined, and said so
    assert math.isnan(r1.pr_sched_attitude) and math.isnan(r1.pr_q_attitude)
    assert math.isnan(r1.pr_sched_mass_rate) and math.isnan(r2.pr_q_mass_rate)
    assert "pr_q_attitude undefined (attitude error constant)" in r1.notes
    assert "pr_q_mass_rate undefined (m_dot/m_dot_ref constant)" in r2.notes


def test_figures_are_valid_pngs(run_file, tmp_path):
    reports = analyse_recording(run_file, figures_dir=tmp_path / "fig")
    assert len(reports) == 2
    for r in reports:
        data = Path(r.figure).read_bytes()
        assert data[:8] == PNG_MAGIC and len(data) > 10_000


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "lander_analysis", *args],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


def test_report_cli_prints_json(run_file):
    result = _cli("report", str(run_file), "--json")
    assert result.returncode == 0, result.stderr
    doc = json.loads(result.stdout)
    assert [e["episode"] for e in doc["episodes"]] == [1, 2]
    e1 = doc["episodes"][0]
    assert e1["rmse_position_m"] == pytest.approx(0.5, rel=1e-9)
    assert e1["pr_q_attitude"] is None  # NaN is written as null
    for key in (
        "rmse_position_m_kdtree",
        "rmse_velocity_m_s_kdtree",
        "rmse_attitude_kdtree",
        "rmse_attitude_deg_kdtree",
        "rmse_mass_kg_kdtree",
        "rmse_mass_rate_kg_s_kdtree",
        "pr_sched_attitude",
        "pr_sched_mass_rate",
        "pr_q_mass_rate",
        "pr_q_sched",
        "t_f_guidance_s",
        "t_f_measured_s",
        "mcap",
        "landed",
        "reason",
    ):
        assert key in e1


def test_report_cli_exits_2_on_a_missing_or_foreign_file(tmp_path):
    missing = _cli("report", str(tmp_path / "nothing.mcap"))
    assert missing.returncode == 2 and "no such file" in missing.stderr
    foreign = tmp_path / "notes.mcap"
    foreign.write_text("this is not a recording\n")
    bad = _cli("report", str(foreign), "--json")
    assert bad.returncode == 2 and "not an MCAP file" in bad.stderr
    assert bad.stdout == ""


def test_main_returns_1_for_a_recording_without_episodes(tmp_path, capsys):
    with mcap_record.McapRecordWriter(tmp_path / "empty.mcap") as w:
        w.add_channel(topics.STATE.name, topics.STATE.type_name)
    assert main(["report", str(tmp_path / "empty.mcap")]) == 1
    assert "holds no episode" in capsys.readouterr().err
    with pytest.raises(RecordingError, match="no such file"):
        read_recording(tmp_path / "none.mcap")


# --- messages that cannot be decoded ---------------------------------------------------------


def _command_payload(episode: int = 1, tick: int = 5) -> bytes:
    from synthetic_run import command_message, encoder

    return encoder(topics.COMMAND.name)(command_message(episode, tick, tick - 1))


@pytest.fixture(scope="module")
def spoiled_file(tmp_path_factory) -> Path:
    """The synthetic run plus what a stray participant published: a truncated command in the
    middle of episode 1, an empty state and garbage on the status topic."""
    good = _command_payload()
    return write_synthetic_run(
        tmp_path_factory.mktemp("spoiled") / "spoiled.mcap",
        extra=(
            (topics.COMMAND.name, good[: len(good) // 2], 100.0 + 2.0),
            (topics.STATE.name, b"", 100.0 + 3.0),
            (topics.STATUS.name, b"\x00\x01\x00\x00" + b"\xff" * 7, 200.0 + 1.0),
        ),
    )


def test_undecodable_messages_are_counted_and_the_rest_analysed(run_file, spoiled_file):
    rec = read_recording(spoiled_file)
    assert rec.bad_messages == {
        topics.COMMAND.name: 1,
        topics.STATE.name: 1,
        topics.STATUS.name: 1,
    }
    assert rec.bad_message_count == 3
    clean = {r.episode: r.to_dict() for r in analyse_recording(run_file)}
    spoiled = {r.episode: r for r in analyse_recording(spoiled_file)}
    assert sorted(spoiled) == sorted(clean) == [1, 2]
    for number, report in spoiled.items():
        figures = report.to_dict()
        for key in ("rmse_position_m", "rmse_velocity_m_s", "rmse_mass_kg", "t_f_measured_s"):
            assert figures[key] == pytest.approx(clean[number][key], nan_ok=True), key
        assert figures["outcome"] == clean[number]["outcome"]
        assert any("3 message(s) could not be decoded" in n for n in report.notes)


def test_a_truncated_message_fails_the_strict_decoder_only(spoiled_file):
    from lander_analysis.recording import decode_all

    raw = read_raw(spoiled_file)
    with pytest.raises(RecordingError, match="cannot be decoded"):
        decode_all(raw)


def test_report_cli_counts_bad_messages_in_json_and_text(spoiled_file):
    result = _cli("report", str(spoiled_file), "--json")
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert data["bad_messages"] == {
        topics.COMMAND.name: 1,
        topics.STATE.name: 1,
        topics.STATUS.name: 1,
    }
    assert len(data["episodes"]) == 2
    assert "3 message(s) could not be decoded" in result.stderr
    text = _cli("report", str(spoiled_file))
    assert text.returncode == 0 and "could not be decoded" in text.stdout


def test_a_clean_recording_reports_no_bad_messages(run_file):
    assert read_recording(run_file).bad_messages == {}
    data = json.loads(_cli("report", str(run_file), "--json").stdout)
    assert data["bad_messages"] == {}


def test_the_latched_status_of_an_episode_before_the_recording_is_left_out(tmp_path):
    # a campaign's graph flies job after job, each recorded into its own file: the recorder of
    # the next job receives the latched status of the last episode of the one before
    from synthetic_run import encoder, status_message

    before = status_message(20, 4, 1, "all four feet down and at rest", 19.9, 600.0)
    extra = ((topics.STATUS.name, encoder(topics.STATUS.name)(before), 50.0),)
    path = write_synthetic_run(tmp_path / "next_job.mcap", extra=extra, first_episode=21)
    recording = read_recording(path)
    assert sorted(recording.episodes) == [21, 22]
    assert recording.earlier_episodes == [20]
    reports, _ = analyse_file(path)
    assert [r.episode for r in reports] == [21, 22]
    assert all(any("left out episode 20" in n for n in r.notes) for r in reports)
    # an episode of statuses only after the first flown one stays (one that was not flown)
    late = status_message(30, 4, 5, "not flown", 0.0, 0.0)
    extra = ((topics.STATUS.name, encoder(topics.STATUS.name)(late), 500.0),)
    path = write_synthetic_run(tmp_path / "late.mcap", extra=extra)
    assert sorted(read_recording(path).episodes) == [1, 2, 30]
