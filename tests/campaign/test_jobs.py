"""Jobs and the result store: a failing job as a result, the dispatch rule with a worker that
dies, the store's pending jobs."""

from __future__ import annotations

import pytest

from lander_bringup.backends import dispatch
from lander_bringup.jobs import DONE, ERROR, LOST, Job, run_job
from lander_bringup.store import ResultStore

pytestmark = pytest.mark.pure


def test_a_job_that_cannot_fly_is_an_error_result(tmp_path):
    result = run_job(Job(id="bad", scenario="no-such-scenario"), tmp_path)
    assert result["status"] == ERROR and "no-such-scenario" in result["reason"]
    assert result["episodes"] == []
    result = run_job(Job(id="bad", scenario="table2-1", engine="rocket"), tmp_path)
    assert result["status"] == ERROR and "engine must be one of" in result["reason"]
    result = run_job(Job(id="bad", scenario="table2-1", gnc="no-such-gnc"), tmp_path)
    assert result["status"] == ERROR and "no-such-gnc" in result["reason"]
    assert result["episodes"] == []


class FakePool:
    """One worker; ``deaths`` says how often the worker dies under each job."""

    def __init__(self, deaths: dict[str, int]) -> None:
        self.deaths = dict(deaths)
        self.current: Job | None = None
        self.order: list[str] = []

    def idle(self) -> bool:
        return self.current is None

    def busy(self) -> bool:
        return self.current is not None

    def submit(self, job: Job) -> None:
        self.current = job
        self.order.append(job.id)

    def wait_events(self):
        job, self.current = self.current, None
        if self.deaths.get(job.id, 0) > 0:
            self.deaths[job.id] -= 1
            return [(job, None, {}, "worker process 1 exited (-9)")]
        return [(job, {"id": job.id, "status": DONE, "reason": "", "episodes": []}, {}, None)]


def test_dispatch_flies_a_lost_job_again_first_and_reports_what_it_cannot():
    jobs = [Job(id=name, scenario="s") for name in ("a", "b", "c")]
    pool, ended = FakePool({"a": 1, "c": 5}), []
    dispatch(pool, jobs, lambda result, blobs: ended.append(result), retries=2)
    assert pool.order == ["a", "a", "b", "c", "c", "c"]  # a lost job goes first again
    by_id = {r["id"]: r for r in ended}
    assert sorted(by_id) == ["a", "b", "c"]  # every job ends with a result
    assert by_id["a"]["status"] == DONE and by_id["a"]["attempts"] == 2
    assert by_id["b"]["attempts"] == 1 and by_id["b"]["lost_attempts"] == []
    assert by_id["c"]["status"] == LOST and by_id["c"]["attempts"] == 3
    assert len(by_id["c"]["lost_attempts"]) == 3


def test_the_store_keeps_results_whole_and_knows_what_is_pending(tmp_path):
    store = ResultStore(tmp_path)
    jobs = [Job(id=name, scenario="s") for name in ("a", "b", "c", "d")]
    store.write_plan({"preset": "x"}, jobs)
    store.write_result({"id": "a", "status": DONE, "episodes": [{"x": float("nan")}]},
                       {"recordings/a.mcap": b"mcap"})  # fmt: skip
    store.write_result({"id": "b", "status": ERROR, "episodes": []})
    store.write_result({"id": "c", "status": LOST, "episodes": []})
    assert [j.id for j in store.pending(jobs)] == ["b", "c", "d"]
    assert store.read_result("a")["episodes"] == [{"x": None}]  # JSON has no NaN
    assert (tmp_path / "recordings" / "a.mcap").read_bytes() == b"mcap"
    assert not [p for p in tmp_path.rglob("*.tmp")]
    with pytest.raises(ValueError, match="outside the folder"):
        store.write_result({"id": "e", "status": DONE}, {"../e.mcap": b""})
    assert [Job.from_dict(j) for j in store.read_plan()["jobs"]] == jobs
