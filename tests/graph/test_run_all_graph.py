"""``bringup/run_all.py`` as a process: the whole graph lands the vehicle and records it, a bad
scenario stops before anything starts, and SIGINT stops every child."""

from __future__ import annotations

import json
import math
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from lander_control.gnc import load_gnc

pytestmark = pytest.mark.graph

ROOT = Path(__file__).resolve().parents[2]
RUN_ALL = ROOT / "bringup" / "run_all.py"
#: Keys every episode of the summary JSON carries (README's list of the summary, and ``episode``).
EPISODE_KEYS = (
    "episode", "outcome", "reason", "landed", "touchdown_speed_m_s", "miss_distance_m",
    "fuel_used_kg", "fuel_planned_kg", "t_f_guidance_s", "t_f_measured_s", "rmse_position_m",
    "rmse_velocity_m_s", "rmse_attitude", "rmse_mass_kg", "rmse_mass_rate_kg_s",
    "command_age_p50_ticks", "command_age_p95_ticks", "command_age_max_ticks",
    "command_age_p50_ms", "command_age_p95_ms", "command_age_max_ms", "deadline_misses",
    "clock_deadline_misses", "stale_ticks", "effective_rate", "sim_lateness_s", "mcap",
)  # fmt: skip
#: Keys of the summary that are figures (floats) in every mode.
FIGURE_KEYS = EPISODE_KEYS[4:15]
PHASE_WAITING, PHASE_ENDED = 1, 4  # LanderState.PHASE_*
#: Longest wall time a run_all test may take before it is killed, s.
RUN_TIMEOUT_S = 120.0
#: Longest wait for run_all to stop every child and exit after SIGINT, s.
SIGINT_TIMEOUT_S = 20.0


def run_all_argv(env: dict, *args: str) -> list[str]:
    return [sys.executable, str(RUN_ALL), "--domain-id", env["ROS_DOMAIN_ID"], *args]


def test_lockstep_run_lands_and_records(tmp_path, child_env):
    summary_path, record = tmp_path / "summary.json", tmp_path / "run.mcap"
    argv = run_all_argv(
        child_env,
        "--mode", "lockstep", "--profile", "gfoldlander", "--episodes", "1",
        "--summary-json", str(summary_path), "--record", str(record), "--quiet",
    )  # fmt: skip
    done = subprocess.run(
        argv, env=child_env, capture_output=True, text=True, timeout=RUN_TIMEOUT_S, cwd=tmp_path
    )
    assert done.returncode == 0, f"stdout:\n{done.stdout}\nstderr:\n{done.stderr}"

    summary = json.loads(summary_path.read_text())
    assert summary["mode"] == "lockstep" and summary["profile"] == "gfoldlander"
    (episode,) = summary["episodes"]
    missing = [k for k in EPISODE_KEYS if k not in episode]
    assert not missing, f"summary lacks {missing}"
    assert episode["episode"] == 1
    assert episode["landed"] is True and episode["outcome"] == "landed", episode["reason"]
    assert 0.0 <= episode["miss_distance_m"] < 1.0
    assert 0.0 <= episode["rmse_position_m"] < 5.0
    assert Path(episode["mcap"]) == record.resolve()
    for key in FIGURE_KEYS:
        assert isinstance(episode[key], float) and math.isfinite(episode[key]), key
    # lockstep: every command is flown over the step right after its state, and nothing waits
    assert episode["command_age_max_ticks"] == 0.0 and episode["command_age_p95_ms"] == 0.0
    assert (episode["deadline_misses"], episode["stale_ticks"]) == (0, 0)
    assert episode["clock_deadline_misses"] == 0 and episode["sim_lateness_s"] is None
    assert summary["time_of_flight"] == "scenario" and summary["t_f_guidance_fixed_s"] == 14.0
    assert episode["t_f_guidance_s"] == pytest.approx(14.0)  # the paper's, for table2-6
    # The flight took about the planned time and burned propellant it had.
    assert episode["t_f_measured_s"] == pytest.approx(episode["t_f_guidance_s"], rel=0.2)
    from lander_core.profile import load_profile

    tank_kg = load_profile("gfoldlander").propellant.initial_mass_kg
    # the plan is fuel-optimal for the point mass: the flight cannot beat it by much
    assert 0.0 < 0.9 * episode["fuel_planned_kg"] < episode["fuel_used_kg"] < tank_kg

    from mcap_ros2.reader import read_ros2_messages

    from lander_msgs_py import topics

    states = [m.ros_msg for m in read_ros2_messages(str(record), topics=[topics.STATE.name])]
    ep1 = [s for s in states if s.episode == 1]
    assert ep1, "no state of episode 1 in the recording"
    assert ep1[0].phase == PHASE_WAITING and ep1[0].tick == 0
    assert ep1[-1].phase == PHASE_ENDED
    # Lockstep: after the held tick 0, every simulator tick is recorded once, in order.
    flying = [s.tick for s in ep1 if s.phase != PHASE_WAITING]
    assert flying == list(range(1, len(flying) + 1))
    last = ep1[-1]
    end_m = np.array([last.position.x, last.position.y, last.position.z])
    target_m = np.array([-40.0, -10.0, -1.18])  # config/scenarios/table2-6.yaml
    assert np.linalg.norm(end_m - target_m) == pytest.approx(episode["miss_distance_m"], abs=0.05)
    speed = math.sqrt(last.velocity.x**2 + last.velocity.y**2 + last.velocity.z**2)
    assert speed < 0.05, "landed means at rest"


def _run(tmp_path, child_env, name: str, *args: str) -> dict:
    summary_path, record = tmp_path / f"{name}.json", tmp_path / f"{name}.mcap"
    argv = run_all_argv(
        child_env, "--scenario", "table2-1", "--profile", "gfoldlander", "--episodes", "1",
        "--summary-json", str(summary_path), "--record", str(record), "--quiet", *args,
    )  # fmt: skip
    done = subprocess.run(
        argv, env=child_env, capture_output=True, text=True, timeout=RUN_TIMEOUT_S, cwd=tmp_path
    )
    assert done.returncode == 0, f"stdout:\n{done.stdout}\nstderr:\n{done.stderr}"
    assert "scheduling          command age p50/p95/max" in done.stdout
    return json.loads(summary_path.read_text())


def test_fast_mode_flies_the_lockstep_episode_as_its_clock_waits_for_the_controller(
    tmp_path, child_env
):
    """With the 60 Hz simulator and controller, every control tick falls on a simulator tick and
    acts on the state published before it: whatever the machine's speed, each command is flown
    over the very next step, which is the lockstep flight, to the last bit."""
    fast = _run(tmp_path, child_env, "fast", "--mode", "fast", "--rate", "20")
    lockstep = _run(tmp_path, child_env, "lockstep", "--mode", "lockstep")
    (f,), (ls,) = fast["episodes"], lockstep["episodes"]
    assert f["clock_deadline_misses"] == 0, "the machine did not keep up: not the same experiment"
    assert fast["clock"] == "barrier" and f["effective_rate"] > 0.0
    assert (f["command_age_max_ticks"], f["deadline_misses"], f["stale_ticks"]) == (0.0, 0, 0)
    for key in ("fuel_used_kg", "touchdown_speed_m_s", "miss_distance_m", "rmse_position_m"):
        assert f[key] == ls[key], key


def test_an_injected_command_age_is_flown_and_measured(tmp_path, child_env):
    summary = _run(
        tmp_path,
        child_env,
        "late",
        "--mode",
        "lockstep",
        "--latency",
        "fixed:3",
        "--tof",
        "searched",
    )
    (e,) = summary["episodes"]
    assert summary["latency"] == "fixed:3" and summary["time_of_flight"] == "searched"
    assert summary["t_f_guidance_fixed_s"] is None
    # from the third step on every step flies the command of the state three ticks before it
    assert (e["command_age_p50_ticks"], e["command_age_max_ticks"]) == (3.0, 3.0)
    assert e["command_age_max_ms"] == pytest.approx(50.0)
    hist = e["command_age_histogram"]  # the first three steps: no command that old yet
    assert {k: hist[k] for k in ("0", "1", "2")} == {"0": 1, "1": 1, "2": 1}
    assert set(hist) == {"0", "1", "2", "3"} and hist["3"] > 300


def test_malformed_scenario_exits_2_naming_the_field(tmp_path, child_env):
    scenario = yaml.safe_load((ROOT / "config" / "scenarios" / "table2-1.yaml").read_text())
    scenario["initial"]["position_m"] = [1, 2]
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(scenario))
    record = tmp_path / "never.mcap"
    done = subprocess.run(
        run_all_argv(child_env, "--scenario", str(path), "--record", str(record), "--quiet"),
        env=child_env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2, f"stdout:\n{done.stdout}\nstderr:\n{done.stderr}"
    assert "initial.position_m" in done.stderr
    # Stopped while checking its arguments: no run announced, no recording, no logs written.
    assert done.stdout == ""
    assert not record.exists(), "nothing may start on a bad scenario"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.yaml", "ros_log"]
    assert not any(Path(child_env["ROS_LOG_DIR"]).iterdir()), "a ROS process was started"


def _stat(pid: int) -> tuple[int, str, int] | None:
    """(parent pid, state, start time) of ``pid`` from /proc, or None when it is gone."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = text.rsplit(")", 1)[1].split()
    return int(fields[1]), fields[0], int(fields[19])


def _children(pid: int) -> dict[int, int]:
    """Processes whose parent is ``pid``: {pid: start time}."""
    found = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            info = _stat(int(entry))
            if info is not None and info[0] == pid:
                found[int(entry)] = info[2]
    return found


def _alive(pid: int, start_time: int) -> bool:
    info = _stat(pid)
    return info is not None and info[2] == start_time and info[1] != "Z"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_sigint_stops_run_all_and_every_child(tmp_path, child_env):
    argv = run_all_argv(
        child_env, "--mode", "realtime", "--quiet", "--record", str(tmp_path / "run.mcap")
    )
    proc = subprocess.Popen(
        argv,
        env=child_env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # a SIGINT for this test only, never for pytest's group
    )
    lines: queue.Queue = queue.Queue()
    threading.Thread(target=lambda: [lines.put(x) for x in proc.stdout], daemon=True).start()
    try:
        seen = []
        deadline = time.monotonic() + 90.0
        while not any("graph connected" in x for x in seen):
            assert time.monotonic() < deadline, "never connected:\n" + "".join(seen)
            assert proc.poll() is None, "run_all exited early:\n" + "".join(seen)
            try:
                seen.append(lines.get(timeout=0.5))
            except queue.Empty:
                pass
        children = _children(proc.pid)
        assert len(children) == 5, f"expected recorder, guidance, sim, control, bridge: {children}"
        assert all(_alive(pid, t) for pid, t in children.items())

        proc.send_signal(signal.SIGINT)
        try:
            stderr = proc.communicate(timeout=SIGINT_TIMEOUT_S)[1]
        except subprocess.TimeoutExpired:
            pytest.fail(f"run_all still running {SIGINT_TIMEOUT_S:g} s after SIGINT")
        assert proc.returncode == 2, stderr
        assert "interrupted" in stderr
        left = [pid for pid, t in children.items() if _alive(pid, t)]
        assert not left, f"children still running after SIGINT: {left}"
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)  # the session this test started
            proc.wait(timeout=10)


def test_the_improved_gnc_lands_softly_in_the_graph(tmp_path, child_env):
    summary_path = tmp_path / "summary.json"
    argv = run_all_argv(
        child_env,
        "--mode", "lockstep", "--gnc", "improved", "--scenario", "table2-1", "--episodes", "1",
        "--summary-json", str(summary_path), "--record", str(tmp_path / "run.mcap"), "--quiet",
    )  # fmt: skip
    done = subprocess.run(
        argv, env=child_env, capture_output=True, text=True, timeout=RUN_TIMEOUT_S, cwd=tmp_path
    )
    assert done.returncode == 0, f"stdout:\n{done.stdout}\nstderr:\n{done.stderr}"
    assert "gnc improved" in done.stdout
    summary = json.loads(summary_path.read_text())
    assert summary["gnc"] == "improved"
    (episode,) = summary["episodes"]
    assert episode["landed"] is True, episode["reason"]
    # the judge's touchdown figures reach the summary: straight down at the planned speed
    planned = load_gnc("improved").terminal_descent.speed_m_s
    assert episode["touchdown_vertical_speed_m_s"] == pytest.approx(planned, abs=0.05)
    assert episode["touchdown_horizontal_speed_m_s"] < 0.05
    assert episode["touchdown_tilt_deg"] < 3.0
    assert 0.0 < episode["max_tilt_in_flight_deg"] < 25.0
    # it re-plans at 2 Hz: it tracks the path in force; each re-plan leaves the first plan a bit
    assert episode["replans"] > 0
    assert episode["rmse_position_m_in_force"] < 0.2
    assert episode["fuel_used_kg"] == pytest.approx(episode["fuel_planned_kg"], rel=0.05)


def test_lockstep_improved_run_replans_and_records_the_paths_in_force(tmp_path, child_env):
    """The improved GNC re-plans at 2 Hz in the graph: the summary counts the re-plans and the
    recording holds every path in force, each command naming the one it followed."""
    from lander_analysis.recording import read_recording

    summary_path, record = tmp_path / "summary.json", tmp_path / "run.mcap"
    argv = run_all_argv(
        child_env,
        "--mode", "lockstep", "--scenario", "table2-1", "--gnc", "improved", "--episodes", "1",
        "--summary-json", str(summary_path), "--record", str(record), "--quiet", "--no-bridge",
    )  # fmt: skip
    done = subprocess.run(
        argv, env=child_env, capture_output=True, text=True, timeout=3 * RUN_TIMEOUT_S,
        cwd=tmp_path,
    )  # fmt: skip
    assert done.returncode == 0, f"stdout:\n{done.stdout}\nstderr:\n{done.stderr}"
    (episode,) = json.loads(summary_path.read_text())["episodes"]
    assert episode["landed"] is True, episode["reason"]
    assert episode["replans"] > 0 and episode["replans_failed"] is not None
    assert episode["replan_cpu_mean_ms"] > 0.0
    assert math.isfinite(episode["rmse_position_m_in_force"])
    data = read_recording(record).episodes[1]
    ids = data.commands.path_id[~data.commands.thrust_off]
    assert ids.min() >= 1 and np.all(np.diff(ids) >= 0)  # a new path only ever takes over
    assert len(np.unique(ids)) == episode["replans"] + 1  # the first plan and each re-plan
    assert set(np.unique(ids)) == set(data.paths_in_force)
    assert [p.replan for _i, p in sorted(data.paths_in_force.items())][1:] == [True] * (
        episode["replans"]
    )
