"""Where a campaign's jobs run: worker processes on this machine, or actors on a Ray cluster.

Both backends keep a pool of long-lived workers, each running one job at a time with
:func:`lander_bringup.jobs.run_job` (so a worker keeps its engine, its guidance planner or its
node graph, from job to job), and share one dispatch rule (:func:`dispatch`):

- a job goes to the next idle worker, in the order given;
- a worker that dies (killed, crashed, its machine gone) loses only the job it was running; that
  job is queued again, first, up to ``retries`` times, and then reported as ``lost`` with the
  reason. A new worker takes the dead one's place. Nothing is dropped silently: every job ends
  with a result (done, error or lost) handed to ``on_result``.

``local`` starts ``jobs`` worker processes here and needs nothing installed or started.
``ray`` connects to an existing cluster (``ray.init(address=...)``), starts one actor per
worker (``num_cpus`` each) and gathers every file a job wrote back into the result folder: a
worker stages its outputs in a folder of its own and returns them with the result.
"""

from __future__ import annotations

import multiprocessing
import shutil
import signal
import sys
import tempfile
import time
from collections import Counter, deque
from collections.abc import Callable
from multiprocessing.connection import wait
from pathlib import Path
from typing import Any

from lander_bringup.jobs import LOST, Job, close_engines, run_job

BACKENDS = ("local", "ray")
#: How many dead workers a pool replaces before it gives up (a worker that cannot start).
MAX_REPLACEMENTS = 8
#: Wait for a worker to stop its engine cleanly before it is killed, s.
CLOSE_TIMEOUT_S = 60.0

OnResult = Callable[[dict[str, Any], dict[str, bytes]], None]


def dispatch(pool, jobs: list[Job], on_result: OnResult, *, retries: int) -> None:
    """Run ``jobs`` on ``pool`` (see the module docstring); returns when every job has ended."""
    queue = deque(jobs)
    attempts: Counter[str] = Counter()
    lost_reasons: dict[str, list[str]] = {}
    while queue or pool.busy():
        while queue and pool.idle():
            job = queue.popleft()
            attempts[job.id] += 1
            pool.submit(job)
        for job, result, blobs, lost in pool.wait_events():
            if lost is not None:
                lost_reasons.setdefault(job.id, []).append(lost)
                if attempts[job.id] <= retries:
                    queue.appendleft(job)
                    continue
                result = {
                    "id": job.id,
                    "status": LOST,
                    "reason": f"worker lost {attempts[job.id]} time(s): {lost}",
                    "episodes": [],
                }
                blobs = {}
            result["attempts"] = attempts[job.id]
            result["lost_attempts"] = lost_reasons.get(job.id, [])
            on_result(result, blobs)


# --- local -----------------------------------------------------------------------------------


def _local_worker(conn, out_dir: str) -> None:
    """A local worker process: run the jobs the driver sends until told to close."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the driver decides; Ctrl-C reaches it too

    def _stop(signum, frame):
        raise SystemExit(0)

    signal.signal(signal.SIGTERM, _stop)
    try:
        while True:
            message = conn.recv()
            if message[0] == "close":
                break
            conn.send(("result", run_job(Job.from_dict(message[1]), out_dir)))
    except (EOFError, OSError, SystemExit):
        pass
    finally:
        close_engines()


class LocalPool:
    def __init__(self, n_workers: int, out_dir: Path) -> None:
        self._ctx = multiprocessing.get_context("spawn")
        self._out_dir = str(out_dir)
        self._workers: list[dict[str, Any]] = []
        self._replacements = 0
        for _ in range(n_workers):
            self._workers.append(self._start())

    def _start(self) -> dict[str, Any]:
        parent, child = self._ctx.Pipe()
        process = self._ctx.Process(
            target=_local_worker, args=(child, self._out_dir), name="campaign-worker"
        )
        process.start()
        child.close()
        return {"process": process, "conn": parent, "job": None}

    def idle(self) -> bool:
        return any(w["job"] is None for w in self._workers)

    def busy(self) -> bool:
        return any(w["job"] is not None for w in self._workers)

    def submit(self, job: Job) -> None:
        worker = next(w for w in self._workers if w["job"] is None)
        worker["job"] = job
        try:
            worker["conn"].send(("run", job.to_dict()))
        except (BrokenPipeError, OSError):
            pass  # the worker died while idle: wait_events reports it lost, and the job is retried

    def wait_events(self):
        busy = [w for w in self._workers if w["job"] is not None]
        handles = {}
        for w in busy:
            handles[w["conn"]] = w
            handles[w["process"].sentinel] = w
        events, seen = [], set()
        for handle in wait(list(handles), timeout=1.0):
            worker = handles[handle]
            if id(worker) in seen:
                continue
            seen.add(id(worker))
            job = worker["job"]
            try:
                if worker["conn"].poll():
                    _kind, result = worker["conn"].recv()
                    worker["job"] = None
                    events.append((job, result, {}, None))
                    continue
            except (EOFError, OSError):
                pass
            worker["process"].join(timeout=5.0)
            code = worker["process"].exitcode
            events.append(
                (job, None, {}, f"worker process {worker['process'].pid} exited ({code})")
            )
            self._replace(worker)
        return events

    def _replace(self, worker: dict[str, Any]) -> None:
        self._replacements += 1
        if self._replacements > MAX_REPLACEMENTS:
            raise RuntimeError(f"{self._replacements} workers died: giving up")
        worker["conn"].close()
        self._workers[self._workers.index(worker)] = self._start()

    def close(self, *, kill: bool = False) -> None:
        for w in self._workers:
            if w["process"].is_alive():
                try:
                    if kill:
                        w["process"].terminate()  # SIGTERM: the worker stops its engine
                    else:
                        w["conn"].send(("close",))
                except (BrokenPipeError, OSError):
                    pass
        deadline = time.monotonic() + CLOSE_TIMEOUT_S
        for w in self._workers:
            w["process"].join(timeout=max(0.0, deadline - time.monotonic()))
            if w["process"].is_alive():
                w["process"].kill()
                w["process"].join(timeout=5.0)
            w["conn"].close()


# --- ray -------------------------------------------------------------------------------------


class CampaignWorker:
    """The Ray actor of one worker: jobs run in a staging folder, outputs are sent back."""

    def __init__(self) -> None:
        self._stage = Path(tempfile.mkdtemp(prefix="lander-campaign-"))

    def run(self, job_data: dict[str, Any]) -> tuple[dict[str, Any], dict[str, bytes]]:
        result = run_job(Job.from_dict(job_data), self._stage)
        blobs = {}
        for rel in result.get("files", []):
            path = self._stage / rel
            if path.is_file():
                blobs[rel] = path.read_bytes()
                path.unlink()
        return result, blobs

    def close(self) -> None:
        """Stop the engines, remove the staging folder and end this worker's process normally
        (so its ROS participant releases its shared memory; a killed one leaves it behind)."""
        import ray

        close_engines()
        shutil.rmtree(self._stage, ignore_errors=True)
        ray.actor.exit_actor()


class RayPool:
    def __init__(self, address: str, n_workers: int | None, *, cpus_per_worker: float) -> None:
        import ray

        self._ray = ray
        if not ray.is_initialized():
            ray.init(address=address, log_to_driver=False, configure_logging=False)
        cpus = ray.cluster_resources().get("CPU", 0.0)
        if n_workers is None:
            n_workers = max(1, int(cpus // cpus_per_worker))
        if cpus < cpus_per_worker:
            raise RuntimeError(f"the Ray cluster at {address} has {cpus:g} CPUs, a worker needs "
                               f"{cpus_per_worker:g}")  # fmt: skip
        self.n_workers = n_workers
        self._actor = ray.remote(num_cpus=cpus_per_worker, max_restarts=0)(CampaignWorker)
        self._workers: list[dict[str, Any]] = [self._start() for _ in range(n_workers)]
        self._replacements = 0

    def _start(self) -> dict[str, Any]:
        return {"actor": self._actor.remote(), "job": None, "ref": None}

    def idle(self) -> bool:
        return any(w["job"] is None for w in self._workers)

    def busy(self) -> bool:
        return any(w["job"] is not None for w in self._workers)

    def submit(self, job: Job) -> None:
        worker = next(w for w in self._workers if w["job"] is None)
        worker["job"], worker["ref"] = job, worker["actor"].run.remote(job.to_dict())

    def wait_events(self):
        ray = self._ray
        busy = {w["ref"]: w for w in self._workers if w["ref"] is not None}
        ready, _ = ray.wait(list(busy), num_returns=1, timeout=1.0)
        events = []
        for ref in ready:
            worker = busy[ref]
            job = worker["job"]
            worker["job"] = worker["ref"] = None
            try:
                result, blobs = ray.get(ref)
            except ray.exceptions.RayActorError as exc:
                events.append((job, None, {}, f"Ray actor died: {type(exc).__name__}"))
                self._replace(worker)
                continue
            events.append((job, result, blobs, None))
        return events

    def _replace(self, worker: dict[str, Any]) -> None:
        self._replacements += 1
        if self._replacements > MAX_REPLACEMENTS:
            raise RuntimeError(f"{self._replacements} Ray workers died: giving up")
        self._ray.kill(worker["actor"], no_restart=True)
        self._workers[self._workers.index(worker)] = self._start()

    def close(self, *, kill: bool = False) -> None:
        ray = self._ray
        if not kill:
            pending = [w["actor"].close.remote() for w in self._workers]
            deadline = time.monotonic() + CLOSE_TIMEOUT_S
            for ref in pending:
                try:
                    ray.get(ref, timeout=max(1.0, deadline - time.monotonic()))
                except ray.exceptions.RayActorError:
                    pass  # the actor exited, as close() asks
                except Exception as exc:  # noqa: BLE001 - the actors are killed below either way
                    print(f"campaign: a Ray worker did not close cleanly: {exc}", file=sys.stderr)
        for w in self._workers:
            ray.kill(w["actor"], no_restart=True)
        ray.shutdown()


def make_pool(backend: str, *, jobs: int | None, out_dir: Path, address: str | None,
              cpus_per_worker: float):  # fmt: skip
    if backend == "local":
        return LocalPool(jobs or 1, out_dir)
    if backend == "ray":
        if not address:
            raise ValueError("--backend ray needs --address HOST:PORT of the cluster")
        return RayPool(address, jobs, cpus_per_worker=cpus_per_worker)
    raise ValueError(f"--backend must be one of {BACKENDS}, got {backend!r}")
