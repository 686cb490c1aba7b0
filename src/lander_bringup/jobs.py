"""Campaign jobs: what one job flies, and the worker side that flies it on an engine.

A :class:`Job` is one scenario flown ``episodes`` times by one engine, with the options of
``run_all.py`` (mode, profile, GNC, allocation, reference, time of flight, injected command age
and its seed, the fast-mode clock, the bridge). :func:`run_job` runs in a worker process (a local
worker or a Ray actor) and keeps the engine it built for the next job of that process:

- ``offline``: :mod:`lander_bringup.offline`'s in-process episode (deterministic, the order of
  ``lockstep`` mode), with one :class:`~lander_guidance.search.GuidancePlanner` kept for all the
  worker's episodes, as the guidance node keeps one for all of a graph's; the GNC applied as the
  offline runner applies it (:class:`~lander_control.gnc.GncSelection`: its controller
  parameters, then ``allocation`` / ``reference``, and its guidance options on the scenario);
  each episode analysed as a recording would be (the figures of ``run_all.py``'s summary);
- ``graph``: the node graph of ``run_all.py`` (:mod:`lander_bringup.graph_engine`), started once
  and reused while the jobs need the same controller problem and options.

A job never raises: a failure is a result with status ``error`` and the reason. Outputs are
written under the job's output folder, at the relative paths the result lists in ``files``.
"""

from __future__ import annotations

import os
import socket
import time
import traceback
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from lander_control.gnc import DEFAULT_GNC
from lander_core.scenario import TimeOfFlight

#: The engines a job can run on.
ENGINES = ("graph", "offline")

#: Job result statuses: flown (whatever the episodes' outcomes), failed to fly, worker lost.
DONE, ERROR, LOST = "done", "error", "lost"


@dataclass(frozen=True)
class Job:
    id: str  # unique in the campaign; the result file's stem
    scenario: str  # a shipped scenario name, or the file name ``scenario_text`` is written to
    episodes: int = 1
    engine: str = "offline"
    mode: str = "lockstep"  # graph: lockstep, fast or realtime; offline: always lockstep order
    rate: float = 10.0  # time factor of fast mode
    profile: str | None = None
    allocation: str | None = None
    reference: str | None = None
    replan_hz: float | None = None  # --replan-hz: in-flight re-planning rate (None: the GNC's)
    gnc: str = DEFAULT_GNC  # lander_control.gnc: a config/gnc name or a YAML file
    tof: str = TimeOfFlight.SCENARIO.value  # --tof: the guidance's time of flight
    latency: str | None = None  # --latency model (lander_core.latency), or None
    latency_seed: int = 0  # --latency-seed: the injected ages' seed (with the episode number)
    free_clock: bool = False  # graph, fast mode: /clock free of the controller
    bridge: bool = False  # graph: also start the standard-message bridge
    scenario_text: str | None = None  # the scenario file's content (an envelope draw)
    record: str | None = None  # graph: the recording's path relative to the output folder
    meta: dict[str, Any] = field(default_factory=dict)  # what the report needs, not flown

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Job:
        return cls(**data)

    @property
    def scenario_file(self) -> str | None:
        """Where ``scenario_text`` is written, relative to the output folder."""
        return f"scenarios/{self.scenario}" if self.scenario_text is not None else None

    def scenario_arg(self, out_dir: Path) -> str:
        """What ``--scenario`` names: the written file, or the shipped name."""
        if self.scenario_text is None:
            return self.scenario
        return str(Path(out_dir) / self.scenario_file)

    def check(self) -> None:
        if self.engine not in ENGINES:
            raise ValueError(f"job {self.id}: engine must be one of {ENGINES}, got {self.engine}")
        if self.episodes < 1:
            raise ValueError(f"job {self.id}: episodes must be >= 1, got {self.episodes}")


def write_scenario(job: Job, out_dir: Path) -> None:
    if job.scenario_text is None:
        return
    path = Path(out_dir) / job.scenario_file
    path.parent.mkdir(parents=True, exist_ok=True)
    if not path.is_file() or path.read_text() != job.scenario_text:
        tmp = path.with_suffix(path.suffix + f".{os.getpid()}.tmp")
        tmp.write_text(job.scenario_text)
        os.replace(tmp, path)


def worker_info() -> dict[str, Any]:
    return {"host": socket.gethostname(), "pid": os.getpid()}


# --- the worker side -----------------------------------------------------------------------------

_ENGINES: dict[str, Any] = {}


def run_job(job: Job, out_dir: str | Path) -> dict[str, Any]:
    """Fly ``job`` on its engine in this process; outputs under ``out_dir``. Never raises."""
    start = time.monotonic()
    out_dir = Path(out_dir)
    result: dict[str, Any] = {"id": job.id, "status": DONE, "reason": "", "episodes": []}
    try:
        job.check()
        write_scenario(job, out_dir)
        engine = _engine(job.engine)
        result.update(engine.run(job, out_dir))
    except Exception as exc:  # noqa: BLE001 - a job's failure is its result, never the worker's
        result.update(
            status=ERROR,
            reason=f"{type(exc).__name__}: {exc}",
            traceback=traceback.format_exc(limit=8),
        )
    result["worker"] = worker_info()
    result["wall_time_s"] = time.monotonic() - start
    return result


def close_engines() -> None:
    """Stop what the engines of this process keep (the graph's nodes)."""
    while _ENGINES:
        _name, engine = _ENGINES.popitem()
        engine.close()


def _engine(name: str):
    if name not in _ENGINES:
        if name == "offline":
            _ENGINES[name] = OfflineEngine()
        else:
            from lander_bringup.graph_engine import GraphEngine

            _ENGINES[name] = GraphEngine()
    return _ENGINES[name]


class OfflineEngine:
    """In-process episodes; one guidance planner kept for every episode of this worker."""

    def __init__(self) -> None:
        from lander_guidance.search import GuidancePlanner

        self._planner = GuidancePlanner()
        self._paths = None  # the re-planning path service, made on first use
        self._profiles: dict[str, Any] = {}

    def run(self, job: Job, out_dir: Path) -> dict[str, Any]:
        from lander_bringup import offline
        from lander_bringup.run import resolve_latency
        from lander_control.gnc import load_gnc
        from lander_core.profile import load_profile
        from lander_core.scenario import load_scenario

        scenario = load_scenario(job.scenario_arg(out_dir)).with_time_of_flight(job.tof)
        name = scenario.profile_name(job.profile)
        if name not in self._profiles:
            self._profiles[name] = load_profile(name)
        gnc = load_gnc(job.gnc or DEFAULT_GNC)  # a plan written before GNCs were chosen: None
        overrides = {
            key: value
            for key, value in (
                ("allocation_method", job.allocation),
                ("reference_mode", job.reference),
            )
            if value
        }
        if job.replan_hz is not None:
            overrides["replan_hz"] = float(job.replan_hz)
        config = gnc.controller_config(self._profiles[name].name, overrides)
        scenario = gnc.apply(scenario, config, time_of_flight=job.tof)
        latency = resolve_latency(job.latency, set_name=scenario.name)
        rows = []
        for number in range(1, job.episodes + 1):
            episode = offline.fly(
                scenario,
                self._profiles[name],
                control=config,
                planner=self._planner,
                service=self._service(config),
                latency=latency,
                latency_seed=job.latency_seed,
                episode=number,
                analyse=True,
            )
            # the analysis figures first (those of a recording), the verdict and plan over them
            figures = episode.report.to_dict(json_safe=True) if episode.report is not None else {}
            row = {**figures, "gnc": gnc.name, **episode.summary(), "episode": number, "mcap": ""}
            rows.append(row)
        return {"episodes": rows, "profile": name, "files": []}

    def _service(self, config):
        """The worker's re-planning path service (kept warm across its jobs), None when the
        controller does not re-plan."""
        if config.replan_hz <= 0.0:
            return None
        if self._paths is None:
            from lander_guidance.replan import PathService, repeatable

            self._paths = PathService(self._planner, repeatable())  # offline: repeatable
        return self._paths

    def close(self) -> None:
        self._planner = self._paths = None
