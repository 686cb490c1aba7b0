"""A campaign's result folder: its plan, one result file per finished job, written atomically.

Layout::

    campaign.json        the plan (options and every job), written before the first job runs,
                         and the wall time and counts once the campaign ends
    results/<job>.json   one per job that ended (done, error, or lost with its worker)
    scenarios/           the scenario files of the jobs that carry one (envelope draws)
    recordings/, logs/   what the engines wrote

A result file appears whole or not at all (written beside, then renamed), after every file it
lists, so a campaign interrupted at any point resumes from what the folder holds: the jobs
without a result file, or whose result says they were not flown (``error``, ``lost``).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

from lander_bringup.jobs import DONE, Job

PLAN_FILE = "campaign.json"
RESULTS_DIR = "results"


def write_atomic(path: Path, data: bytes | str) -> None:
    """Write ``path`` so that a reader sees the old content or the new one, never a part."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as stream:
        stream.write(data.encode() if isinstance(data, str) else data)
        stream.flush()
        os.fsync(stream.fileno())
    os.replace(tmp, path)


def json_safe(value: Any) -> Any:
    """``value`` with every NaN or infinity replaced by None (JSON has neither)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value


def _json(data: Any) -> str:
    return json.dumps(json_safe(data), indent=2, allow_nan=False, default=str)


class ResultStore:
    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder).resolve()

    # --- the plan --------------------------------------------------------------------------------

    @property
    def plan_path(self) -> Path:
        return self.folder / PLAN_FILE

    def write_plan(self, options: dict[str, Any], jobs: list[Job], **extra: Any) -> None:
        plan = {"options": options, "jobs": [j.to_dict() for j in jobs], **extra}
        write_atomic(self.plan_path, _json(plan))

    def read_plan(self) -> dict[str, Any]:
        if not self.plan_path.is_file():
            raise FileNotFoundError(f"{self.folder}: no {PLAN_FILE}: not a campaign folder")
        return json.loads(self.plan_path.read_text())

    def update_plan(self, **fields: Any) -> None:
        plan = self.read_plan()
        plan.update(fields)
        write_atomic(self.plan_path, _json(plan))

    # --- results ---------------------------------------------------------------------------------

    def result_path(self, job_id: str) -> Path:
        return self.folder / RESULTS_DIR / f"{job_id}.json"

    def write_result(self, result: dict[str, Any], blobs: dict[str, bytes] | None = None) -> None:
        """Write the files a worker sent back (``blobs``, by relative path), then the result."""
        for rel, data in (blobs or {}).items():
            target = (self.folder / rel).resolve()
            if self.folder not in target.parents:
                raise ValueError(f"result of {result['id']}: file {rel!r} outside the folder")
            write_atomic(target, data)
        write_atomic(self.result_path(result["id"]), _json(result))

    def read_result(self, job_id: str) -> dict[str, Any] | None:
        path = self.result_path(job_id)
        return json.loads(path.read_text()) if path.is_file() else None

    def results(self, jobs: list[Job]) -> dict[str, dict[str, Any]]:
        """The results there are, by job id."""
        out = {}
        for job in jobs:
            result = self.read_result(job.id)
            if result is not None:
                out[job.id] = result
        return out

    def pending(self, jobs: list[Job]) -> list[Job]:
        """The jobs still to fly: no result, or a result that says they were not flown."""
        done = {k for k, r in self.results(jobs).items() if r.get("status") == DONE}
        return [j for j in jobs if j.id not in done]
