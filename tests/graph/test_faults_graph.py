"""Faults injected on purpose and the honest outcomes of ``bringup/run_all.py``, as processes.

Each run must complete, name the fault and its effect (printed and in the summary JSON), exit
with the documented code (0 every episode landed and every node ran to the end, 1 an episode
did not land or a node was lost, 2 interrupted), and leave a recording the plain ``mcap``
reader reads, no process and no shared memory entry of its participants behind.
"""

from __future__ import annotations

import json
import os
import queue
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import yaml
from hygiene import ShmLedger, process_tree

from lander_bringup import shm

pytestmark = pytest.mark.graph

ROOT = Path(__file__).resolve().parents[2]
RUN_ALL = ROOT / "bringup" / "run_all.py"
#: Longest wall time a run may take before it is killed, s.
RUN_TIMEOUT_S = 180.0
#: Longest wait for run_all to stop after a signal, s.
SIGNAL_TIMEOUT_S = 30.0
PHASE_WAITING, PHASE_FLYING, PHASE_ENDED = 1, 2, 4  # LanderState.PHASE_*
EXIT_LANDED, EXIT_FAILED, EXIT_INTERRUPTED = 0, 1, 2


def _argv(env: dict, tmp_path: Path, *args: str) -> list[str]:
    return [
        sys.executable, str(RUN_ALL), "--domain-id", env["ROS_DOMAIN_ID"],
        "--record", str(tmp_path / "run.mcap"), "--summary-json", str(tmp_path / "summary.json"),
        *args,
    ]  # fmt: skip


def _left_processes(tmp_path: Path) -> list[int]:
    """Live processes started for this run (their ROS log folder is under ``tmp_path``)."""
    marker = f"ROS_LOG_DIR={tmp_path / 'logs'}".encode()
    found = []
    for pid in shm.pids():
        try:
            environ = Path(f"/proc/{pid}/environ").read_bytes()
        except OSError:
            continue
        if marker in environ:
            found.append(pid)
    return found


def _named(pid: int) -> str:
    try:
        argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
    except OSError:
        return f"{pid} (gone)"
    return f"{pid} " + " ".join(a.decode(errors="replace") for a in argv[:3])


class RunShm:
    """The shared memory of one run's processes (run_all and its children), watched while it
    runs (:class:`hygiene.ShmLedger` with the run as its root)."""

    def __init__(self, env: dict) -> None:
        self._env = env
        self.ledger: ShmLedger | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.holders: dict[str, set[str]] = {}  # entry -> "pid command" of its holders

    def watch(self, pid: int) -> None:
        self.ledger = ShmLedger(int(self._env["ROS_DOMAIN_ID"]), root_pid=pid)
        self._thread = threading.Thread(target=self._loop, daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        while not self._stop.wait(0.2):
            new = self.ledger.new()
            if not new:
                continue
            held = shm.holders(shm.SHM_DIR, process_tree(self.ledger.root_pid))
            for name in new & set(held):
                self.ledger.seen.add(name)
                self.holders.setdefault(name, set()).update(_named(p) for p in held[name])

    def who(self, names: list[str]) -> str:
        """The processes seen holding each of ``names`` (for a failure's message)."""
        return "\n".join(f"  {n}: {sorted(self.holders.get(n, ()))}" for n in names)

    def left(self) -> list[str]:
        """The run's entries still there that no live process holds or locks."""
        self._stop.set()
        self._thread.join()
        ours = {n for n in self.ledger.ours() if (shm.SHM_DIR / n).exists()}
        held = {shm.unit_of(n) for n in shm.holders()}
        return sorted(
            n
            for n in ours
            if shm.unit_of(n) not in held
            and not any(
                shm.lock_is_held(shm.SHM_DIR / (shm.unit_of(n) + s)) for s in shm.LOCK_SUFFIXES
            )
        )


def _readable(record: Path) -> dict[str, int]:
    """Messages per topic, read with the plain mcap reader from the file's summary."""
    from mcap.reader import make_reader

    with record.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics is not None, "no summary: not finished"
    channels = summary.channels
    counts = summary.statistics.channel_message_counts
    return {channels[c].topic: n for c, n in counts.items()}


def _messages(record: Path, topic: str) -> list:
    from mcap_ros2.reader import read_ros2_messages

    return [m.ros_msg for m in read_ros2_messages(str(record), topics=[topic])]


def _states(record: Path) -> list:
    return _messages(record, "/lander/state")


def _run(tmp_path: Path, env: dict, *args: str) -> tuple[subprocess.CompletedProcess, dict]:
    """One run; checks that nothing of it is left and that its recording is readable."""
    watched = RunShm(env)
    argv = _argv(env, tmp_path, "--quiet", *args)
    with subprocess.Popen(
        argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path
    ) as proc:
        watched.watch(proc.pid)
        try:
            stdout, stderr = proc.communicate(timeout=RUN_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            proc.kill()
            stdout, stderr = proc.communicate()
            pytest.fail(f"run_all did not end in {RUN_TIMEOUT_S:g} s:\n{stdout}\n{stderr}")
    done = subprocess.CompletedProcess(argv, proc.returncode, stdout, stderr)
    report = f"exit {done.returncode}\nstdout:\n{done.stdout}\nstderr:\n{done.stderr}"
    assert not _left_processes(tmp_path), "processes of the run left behind\n" + report
    left = watched.left()
    assert not left, (
        f"shared memory left: {left}, held during the run by\n{watched.who(left)}\n" + report
    )
    assert (tmp_path / "summary.json").exists(), report
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["exit_code"] == done.returncode, report
    counts = _readable(tmp_path / "run.mcap")
    assert counts.get("/lander/episode_status", 0) >= 1, counts
    return done, summary


def _kill_time(effect: str, node: str) -> float:
    """The time of a kill, from its fault's effect ("control killed at t = 5.02 s of ...")."""
    found = re.match(rf"{node} killed at t = (\d+\.\d+) s of episode 1", effect)
    assert found, effect
    return float(found.group(1))


def _lockstep(*args: str) -> tuple[str, ...]:
    return ("--mode", "lockstep", "--scenario", "table2-1", "--profile", "gfoldlander", *args)


def test_kill_control_mid_flight_aborts_the_episode_naming_the_controller(tmp_path, child_env):
    done, summary = _run(tmp_path, child_env, *_lockstep("--fault", "kill:control@5s"))
    assert done.returncode == EXIT_FAILED, done.stdout + done.stderr
    (episode,) = summary["episodes"]
    assert episode["outcome"] == "aborted"
    assert episode["reason"].startswith("controller stopped: control killed by SIGKILL")
    assert "--fault kill:control@5s" in episode["reason"]
    assert episode["judged_by"] == "simulator"
    (lost,) = summary["lost_nodes"]
    assert (lost["node"], lost["role"], lost["fault"]) == (
        "control",
        "controller",
        "kill:control@5s",
    )
    (fault,) = summary["faults"]
    assert fault["spec"] == "kill:control@5s"
    t_kill = _kill_time(fault["effect"], "control")
    assert t_kill == pytest.approx(lost["t_s"], abs=0.005)
    # the bringup kills at the first state at or after 5 s that it looks at, and the episode
    # ends after the kill; how many ticks the bringup is behind the simulator (and the
    # controller flies before the signal lands) is the machine's load, not the run's behaviour
    assert 5.0 <= t_kill <= episode["t_f_measured_s"] + 0.005
    assert "node lost: control (controller) killed by SIGKILL" in done.stdout
    assert "episode 1: ABORTED  (controller stopped" in done.stdout
    # the killed participant's shared memory was removed by the run itself
    assert summary["shm_removed"], "a SIGKILLed participant leaves shared memory"
    states = _states(tmp_path / "run.mcap")
    ended = [s for s in states if s.phase == PHASE_ENDED]
    assert ended, "the recording holds the end of the episode"
    assert ended[-1].t_s == pytest.approx(episode["t_f_measured_s"])
    # lockstep: the simulator waits for commands, so it never stepped without one, before the
    # kill or after it; every step it took is in the recording
    applied = _messages(tmp_path / "run.mcap", "/lander/thrust_applied")
    assert not [a.tick for a in applied if a.stale]
    assert [a.tick for a in applied] == list(range(ended[-1].tick))


def test_kill_guidance_at_release_flies_the_plan_it_gave_and_names_the_loss(tmp_path, child_env):
    done, summary = _run(tmp_path, child_env, *_lockstep("--fault", "kill:guidance@0s"))
    assert done.returncode == EXIT_FAILED, done.stdout + done.stderr  # a node was lost
    (episode,) = summary["episodes"]
    # the guidance is needed until release only: the episode flies to its own end
    assert episode["guidance_status"] == "optimal"
    assert episode["outcome"] not in ("aborted", "not_flown"), episode["reason"]
    (lost,) = summary["lost_nodes"]
    assert (lost["node"], lost["fault"]) == ("guidance", "kill:guidance@0s")
    # killed in flight, at the first flying state the bringup looks at
    assert 0.0 <= _kill_time(summary["faults"][0]["effect"], "guidance") < episode["t_f_measured_s"]
    assert f"episode 1 {episode['outcome']}" in summary["faults"][0]["effect"]
    assert "node lost: guidance (guidance) killed by SIGKILL" in done.stdout


def _code_of(episode: dict) -> int:
    return EXIT_LANDED if episode["landed"] else EXIT_FAILED


def test_drop_commands_drops_a_share_of_the_commands_reproducibly(tmp_path, child_env):
    done, summary = _run(tmp_path, child_env, *_lockstep("--fault", "drop-commands:0.2"))
    (episode,) = summary["episodes"]
    assert done.returncode == _code_of(episode)
    assert episode["faults"] == "drop-commands:0.2" and summary["fault_seed"] == 0
    n = episode["n_commands"]
    dropped = episode["dropped_commands"]
    # each command after the release is dropped with p = 0.2: 4 standard deviations
    assert abs(dropped - 0.2 * n) < 4 * (0.2 * 0.8 * n) ** 0.5, (dropped, n)
    (fault,) = summary["faults"]
    assert fault["effect"].startswith(f"{dropped} of {n} commands recorded dropped")
    assert f"faults              drop-commands:0.2: {dropped} commands dropped" in done.stdout
    assert f"fault drop-commands:0.2: {dropped} of {n}" in done.stdout


def test_delay_commands_is_a_command_age_of_three_ticks_at_60_hz(tmp_path, child_env):
    done, summary = _run(tmp_path, child_env, *_lockstep("--fault", "delay-commands:50ms"))
    (episode,) = summary["episodes"]
    assert done.returncode == _code_of(episode)
    assert episode["faults"] == "delay-commands:50ms"
    # lockstep: every command is flown round(0.05 * 60) = 3 ticks after its state
    assert episode["command_age_p50_ticks"] == episode["command_age_max_ticks"] == 3.0
    assert summary["faults"][0]["effect"] == "command age p50/max 3/3 ticks (per episode)"


def test_freeze_state_publishes_one_second_of_frozen_states(tmp_path, child_env):
    done, summary = _run(tmp_path, child_env, *_lockstep("--fault", "freeze-state:1s"))
    (episode,) = summary["episodes"]
    assert done.returncode == _code_of(episode)
    # in flight from the release: ticks 1-59 are within [0, 1 s) at 60 Hz
    assert episode["frozen_states"] == 59
    assert summary["faults"][0]["effect"] == "59 states published frozen, over 1 episode(s)"
    flying = [s for s in _states(tmp_path / "run.mcap") if s.phase == PHASE_FLYING]
    frozen = [s for s in flying if s.t_s < 1.0 - 1e-9]
    assert len(frozen) == 59 and len({(s.position.x, s.position.z) for s in frozen}) == 1
    moving = [s for s in flying if 1.0 - 1e-9 <= s.t_s < 1.1]
    assert moving and moving[0].position.z != frozen[0].position.z


@pytest.fixture
def below_ground(tmp_path) -> Path:
    path = tmp_path / "below.yaml"
    data = yaml.safe_load((ROOT / "config" / "scenarios" / "table2-1.yaml").read_text())
    data.update(name="below-ground", description="starts 5 m below the ground")
    data["initial"]["position_m"] = [40.0, 40.0, -5.0]
    data.pop("paper")
    data["time_of_flight_s"] = 13.0
    path.write_text(yaml.safe_dump(data))
    return path


def test_a_scenario_the_guidance_rejects_is_not_flown(tmp_path, child_env, below_ground):
    done, summary = _run(tmp_path, child_env, "--mode", "lockstep", "--scenario", str(below_ground))
    assert done.returncode == EXIT_FAILED
    (episode,) = summary["episodes"]
    assert episode["outcome"] == "not_flown" and not episode["landed"]
    assert episode["guidance_status"] == "invalid_request"
    assert "below the target altitude" in episode["guidance_reason"]
    assert episode["reason"].startswith("guidance invalid_request: initial.position_m")
    assert "guidance            invalid_request: initial.position_m" in done.stdout
    states = _states(tmp_path / "run.mcap")
    assert states and {s.phase for s in states} <= {PHASE_WAITING, PHASE_ENDED}
    assert {(s.tick, s.position.z) for s in states} == {(0, -5.0)}  # never released


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("signame", ["SIGINT", "SIGTERM"])
def test_a_signal_mid_episode_ends_it_aborted_and_exits_2(tmp_path, child_env, signame):
    watched = RunShm(child_env)
    proc = subprocess.Popen(
        _argv(child_env, tmp_path, "--mode", "realtime", "--scenario", "table2-1"),
        env=child_env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # the signal for this run only, never for pytest's group
    )
    watched.watch(proc.pid)
    lines: queue.Queue = queue.Queue()
    threading.Thread(target=lambda: [lines.put(x) for x in proc.stderr], daemon=True).start()
    try:
        seen: list[str] = []
        deadline = time.monotonic() + RUN_TIMEOUT_S
        # the progress line (stderr, not a terminal: one every 2 s) says when it flies
        while not any("flying" in x for x in seen):
            assert time.monotonic() < deadline, "never flew:\n" + "".join(seen)
            assert proc.poll() is None, "run_all exited early:\n" + "".join(seen)
            try:
                seen.append(lines.get(timeout=0.5))
            except queue.Empty:
                pass
        proc.send_signal(getattr(signal, signame))
        try:
            proc.wait(timeout=SIGNAL_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            pytest.fail(f"run_all still running {SIGNAL_TIMEOUT_S:g} s after {signame}")
        time.sleep(0.5)
        while not lines.empty():
            seen.append(lines.get())
        stderr = "".join(seen)
        assert proc.returncode == EXIT_INTERRUPTED, stderr
        assert f"run_all: interrupted by {signame}; every node stopped" in stderr
        assert "Traceback" not in stderr and "ExternalShutdownException" not in stderr
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)
    assert not _left_processes(tmp_path)
    assert not watched.left()
    counts = _readable(tmp_path / "run.mcap")
    assert counts.get("/lander/state", 0) > 0
    from mcap_ros2.reader import read_ros2_messages

    statuses = [
        m.ros_msg
        for m in read_ros2_messages(str(tmp_path / "run.mcap"), topics=["/lander/episode_status"])
    ]
    last = statuses[-1]
    assert last.phase == PHASE_ENDED and last.reason == f"interrupted by {signame}"
    assert last.outcome == 8  # EpisodeStatus.OUTCOME_ABORTED
