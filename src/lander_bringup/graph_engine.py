"""The graph engine of a campaign worker: ``run_all.py``'s node graph, kept across jobs.

A worker process holds a ROS domain of its own on this machine for as long as it lives (the
run's reservation, :func:`lander_msgs_py.rosenv.reserve_domain`: a free domain, probed in the
socket table and held by a bound socket, so no other run or worker picks it meanwhile, even
between two of this worker's graphs), joins it with the bringup's :class:`Orchestrator` and
starts the nodes exactly as ``run_all.py`` does (its parser, checks and ``node_commands``: the
same options, the same parameters, the worker's run token, the loopback transport). The
guidance, controller and simulator (and the bridge, with ``bridge``) stay up from job to job
while the jobs ask for the same options and the same controller problem (target, limits,
discretisation, time of flight, vehicle): a job's scenario reaches the simulator with the
episode's reset request (its release point, wind, episode limits and plant error), and the
controller plans from the state it is released in. Each job gets a recorder of its own, so each
job leaves one recording, analysed into the same per-episode summary as ``run_all.py``'s.

A job with an injected command age (``latency``) flies in a fresh graph: the injected ages are
seeded with (``latency_seed``, episode number), so its episodes are numbered from 1 as in
``run_all.py``.
"""

from __future__ import annotations

import dataclasses
import json
import os
import re
import signal
import socket
import time
from pathlib import Path
from typing import Any

import numpy as np

from lander_bringup.jobs import Job
from lander_msgs_py import rosenv

#: Wait for a job's recorder to finish its file after SIGTERM, s (then it is stopped by SIGINT).
RECORDER_STOP_S = 30.0
_NO_PATH_LINE = re.compile(r"episode (\d+): no guidance path \((.*)\); thrusters stay off")


def problem_key(problem) -> str:
    """What the controller's plan requests share, whatever the release state: the problem
    without its initial state and name, as text."""
    data = dataclasses.asdict(
        dataclasses.replace(
            problem, initial_pos_m=np.zeros(3), initial_vel_m_s=np.zeros(3), name=""
        )
    )
    return json.dumps(data, sort_keys=True, default=lambda v: np.asarray(v).tolist())


class GraphEngine:
    """One node graph per worker process, restarted only when a job needs another."""

    def __init__(self) -> None:
        self._reservation = rosenv.reserve_domain()  # held until close()
        self.domain_id = self._reservation.domain_id
        self._run_token = rosenv.new_run_token()  # the nodes serve this worker's requests only
        self._joined = False  # rclpy joined at the first job (its logs in that job's folder)
        self._node = self._executor = None
        self._links: tuple = ()  # what the orchestrator waits for besides the lander's links
        self._log_root = self._graph_log = Path()
        self._group = None  # the nodes but the recorder
        self._key: tuple | None = None
        self._episode = 0  # the graph's episode counter (the simulator's numbers)
        self._scenario = ""  # the scenario file the simulator holds
        self._graphs = 0

    # --- one job ---------------------------------------------------------------------------------

    def run(self, job: Job, out_dir: Path) -> dict[str, Any]:
        from lander_bringup import run
        from lander_bringup.processes import ProcessGroup
        from lander_bringup.summary import episode_summaries

        self._join(out_dir)
        args = self._run_args(job, out_dir)
        scenario, profile_name, profile = run.check_args(args)
        record = Path(out_dir) / (job.record or f"recordings/{job.id}.mcap")
        record.parent.mkdir(parents=True, exist_ok=True)
        commands = run.node_commands(
            args,
            scenario=job.scenario_arg(out_dir),
            profile=profile_name,
            record=record,
            run_token=self._run_token,
        )
        self._orchestrator(run.connection_links(args))
        key = (
            job.mode, float(job.rate), profile_name, job.allocation, job.reference, job.gnc,
            job.tof, job.free_clock, job.bridge,
            problem_key(args.flown_scenario.guidance_problem(profile)),  # the GNC's options on
            json.dumps({k: v for k, v in commands.items() if k != "recorder"}, default=str)
            if job.latency else "",
        )  # fmt: skip
        if self._group is not None:
            try:
                self._group.check_alive()
            except RuntimeError:
                self._stop_graph()  # a node died between jobs: start again
        if key != self._key or job.latency is not None:
            self._start_graph(key, commands, job.scenario_arg(out_dir))
        env = self._env("recorder")
        recorder = ProcessGroup(env, self._graph_log / f"recorder-{job.id}")
        ends = []
        try:
            module, ros_args = commands["recorder"]
            self._unblock_signals()
            recorder.start("recorder", module, ros_args)

            def alive() -> None:
                self._group.check_alive()
                recorder.check_alive()

            self._node.wait_connected(
                self._executor, recorder=True, timeout_s=args.connect_timeout, alive=alive
            )
            timeout = self._timeout(scenario, args)
            wanted = job.scenario_arg(out_dir)
            for _ in range(job.episodes):
                self._episode += 1
                reset_to = "" if wanted == self._scenario else wanted
                end = self._node.run_episode(
                    self._executor, self._episode, scenario=reset_to, timeout_s=timeout,
                    watch=lambda state: alive(),  # raises when a node died; else goes on
                )  # fmt: skip
                self._scenario = wanted
                ends.append(end)
        except BaseException:
            self._stop_graph()  # a graph that failed a job is not trusted with the next one
            raise
        finally:
            self._stop_recorder(recorder)
        rows = episode_summaries(ends, record)
        statuses = self._guidance_statuses(record, ends)
        for number, row in enumerate(rows, start=1):
            row["graph_episode"] = row["episode"]
            row["episode"] = number
            row.update(statuses.get(row["graph_episode"], {}))
            row["mcap"] = str(record.relative_to(out_dir))
        return {
            "episodes": rows,
            "profile": profile_name,
            "files": [str(record.relative_to(out_dir))],
            "domain_id": self.domain_id,
        }

    def _join(self, out_dir: Path) -> None:
        """Join this worker's domain (once), on the runs' transport: its log folder, rclpy."""
        if self._joined:
            return
        host_pid = f"{socket.gethostname()}-{os.getpid()}"
        self._log_root = self._graph_log = Path(out_dir) / "logs" / f"worker-{host_pid}"
        env = rosenv.child_env(domain_id=self.domain_id, log_dir=self._log_root / "ros" / "bringup")
        os.environ.update(
            {k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_LOG_DIR", *rosenv.transport_env())}
        )
        for var in rosenv.PROFILE_VARS:  # the loopback profile, whatever the worker had
            os.environ[var] = env[var]
        import rclpy

        rclpy.init()
        self._joined = True

    def _orchestrator(self, links: tuple) -> None:
        """The bringup node of this worker, waiting for ``links`` besides the lander's own
        (a new one when they change: the bridge's are there only when it runs)."""
        if self._node is not None and self._links == links:
            return
        from lander_bringup.orchestrator import Orchestrator
        from lander_msgs_py.executors import BRINGUP_GATHER_S, GatheringExecutor

        self._close_orchestrator()
        self._node = Orchestrator(progress=False, run_token=self._run_token, links=links)
        self._executor = GatheringExecutor(gather_s=BRINGUP_GATHER_S)  # it follows the latest state
        self._executor.add_node(self._node)
        self._links = links

    def _close_orchestrator(self) -> None:
        if self._node is not None:
            self._executor.shutdown()
            self._node.destroy_node()
            self._node = self._executor = None

    def _run_args(self, job: Job, out_dir: Path):
        from lander_bringup import run

        parser = run.build_parser()
        argv = [
            "--scenario", job.scenario_arg(out_dir), "--mode", job.mode, "--rate", str(job.rate),
            "--episodes", str(job.episodes), "--domain-id", str(self.domain_id), "--quiet",
            "--tof", job.tof, "--latency-seed", str(job.latency_seed),
        ]  # fmt: skip
        for flag in ("profile", "gnc", "allocation", "reference", "latency"):
            if getattr(job, flag):
                argv += [f"--{flag}", getattr(job, flag)]
        if job.replan_hz is not None:
            argv += ["--replan-hz", str(job.replan_hz)]
        if job.free_clock:
            argv.append("--free-clock")
        if not job.bridge:
            argv.append("--no-bridge")
        return parser.parse_args(argv)

    def _timeout(self, scenario, args) -> float:
        from lander_bringup.session import EPISODE_SLACK_S

        if args.mode == "lockstep":
            return scenario.episode.timeout_s * 5 + EPISODE_SLACK_S
        speed = args.rate if args.mode == "fast" else 1.0
        return scenario.episode.timeout_s / speed + EPISODE_SLACK_S

    def _guidance_statuses(self, record: Path, ends) -> dict[int, dict[str, Any]]:
        """The status of each episode's guidance path in the recording. The guidance node
        publishes only the paths it answers with success; for an episode without one, the
        controller's log says why (status ``no_path``)."""
        from lander_analysis.recording import RecordingError, read_recording

        try:
            episodes = read_recording(record).episodes
        except RecordingError:
            episodes = {}
        reasons = {}
        log = self._graph_log / "control.log"
        if log.is_file():
            for match in _NO_PATH_LINE.finditer(log.read_text(errors="replace")):
                reasons[int(match.group(1))] = match.group(2)
        out = {}
        for end in ends:
            data = episodes.get(end.episode)
            if data is not None and data.path is not None:
                out[end.episode] = {
                    "guidance_status": data.path.status.label,
                    "guidance_reason": data.path.message,
                }
            else:
                out[end.episode] = {
                    "guidance_status": "no_path",
                    "guidance_reason": reasons.get(end.episode, "no guidance path recorded"),
                }
        return out

    # --- the graph -------------------------------------------------------------------------------

    @staticmethod
    def _stop_recorder(recorder) -> None:
        """Stop a job's recorder while the graph goes on publishing. SIGTERM, not the SIGINT of
        :meth:`ProcessGroup.stop`: rclpy turns SIGTERM into a shutdown at the executor's next
        wait, after the message in hand is written, whereas SIGINT raises KeyboardInterrupt
        wherever the recorder is, and inside a write it leaves a cut record in the last chunk
        (seen here: a recording that no reader opens). ``run_all.py`` stops its recorder last,
        when nothing is published any more, and is not exposed to that."""
        for child in recorder.children:
            if child.running:
                child.process.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + RECORDER_STOP_S
        while any(c.running for c in recorder.children) and time.monotonic() < deadline:
            time.sleep(0.02)
        recorder.stop()  # whatever did not stop; closes the logs

    @staticmethod
    def _unblock_signals() -> None:
        """Children inherit the signal mask of the thread that starts them; a Ray worker's
        task thread blocks signals, so a node started from it would never see the SIGINT
        that stops it cleanly (and a killed node leaves its shared memory)."""
        signal.pthread_sigmask(signal.SIG_SETMASK, [])

    def _env(self, name: str) -> dict[str, str]:
        return rosenv.child_env(domain_id=self.domain_id, log_dir=self._graph_log / "ros" / name)

    def _start_graph(self, key: tuple, commands: dict[str, tuple], scenario: str) -> None:
        from lander_bringup.processes import ProcessGroup

        self._stop_graph()
        self._graphs += 1
        self._graph_log = self._log_root / f"graph-{self._graphs}"
        group = ProcessGroup(self._env("nodes"), self._graph_log)
        self._group = group
        self._unblock_signals()
        for name, (module, ros_args) in commands.items():
            if name != "recorder":
                group.start(name, module, ros_args)
        self._key, self._episode, self._scenario = key, 0, scenario

    def _stop_graph(self) -> None:
        from lander_bringup.session import STOP_ORDER

        if self._group is not None:
            self._group.stop(order=STOP_ORDER)
        self._group, self._key, self._scenario = None, None, ""

    def close(self) -> None:
        self._stop_graph()
        if self._joined:
            import rclpy

            self._close_orchestrator()
            rclpy.try_shutdown()
            # finalise the participant now: a Ray worker is killed after this, and a killed
            # participant leaves its shared memory behind
            rclpy.get_default_context().destroy()
            self._joined = False
        self._reservation.close()
