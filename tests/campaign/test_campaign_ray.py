"""Campaigns on a real Ray cluster started by this module: a head node on loopback with token
authentication and two CPUs, its temporary folder under /tmp, stopped after the tests with
nothing of it left. The results equal the local backend's for the same seed and engine; a worker
killed during a job loses only that job, which is flown again."""

from __future__ import annotations

import os
import signal
import subprocess
import threading

import pytest
from campaign_helpers import (
    FIGURE_KEYS,
    ROOT,
    campaign_argv,
    episodes,
    results,
    run_campaign,
    wait_for,
)

from lander_bringup.ray_local import LocalRayCluster, cmdline, descendants

pytestmark = pytest.mark.ray

SEED = 5
OFFLINE = ("--preset", "envelope", "--seed", str(SEED), "--engine", "offline")


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    from lander_msgs_py.rosenv import child_env

    log_dir = tmp_path_factory.mktemp("ray_ros_log")
    env = child_env(domain_id=int(os.environ["ROS_DOMAIN_ID"]), log_dir=log_dir)
    head = LocalRayCluster(num_cpus=2, base_env=env)
    try:
        yield head
    finally:
        left = head.stop()
    assert not left, f"processes of the Ray cluster still running after it stopped: {left}"
    assert not head.temp_dir.exists()


@pytest.fixture(scope="module")
def local_offline(cluster, tmp_path_factory):
    folder = tmp_path_factory.mktemp("local") / "campaign"
    done = run_campaign(cluster.env, *OFFLINE, "--episodes", "4", "--jobs", "2", "--out",
                        str(folder))  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    return results(folder)


def _watch_sockets(head: LocalRayCluster, proc: subprocess.Popen, seen: list) -> None:
    """The sockets of the cluster's processes, every 0.3 s while the campaign runs."""
    while proc.poll() is None:
        seen.extend(head.sockets())
        threading.Event().wait(0.3)


def test_ray_campaign_equals_local_and_stays_on_loopback(cluster, local_offline, tmp_path):
    folder = tmp_path / "campaign"
    argv = campaign_argv(*OFFLINE, "--episodes", "4", "--backend", "ray", "--address",
                         cluster.address, "--out", str(folder))  # fmt: skip
    proc = subprocess.Popen(argv, env=cluster.env, cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip
    seen: list = []
    watcher = threading.Thread(target=_watch_sockets, args=(cluster, proc, seen), daemon=True)
    watcher.start()
    out, err = proc.communicate(timeout=600)
    watcher.join()
    assert proc.returncode == 0, err[-3000:]
    found = results(folder)
    assert sorted(found) == sorted(local_offline)
    for name, result in found.items():
        assert episodes(result) == episodes(local_offline[name]), name
    workers = {r["worker"]["pid"] for r in found.values()}
    assert all(cmdline(pid).startswith("ray::CampaignWorker") or not cmdline(pid)
               for pid in workers)  # fmt: skip
    listening = {(s.proto, s.address, s.port, s.process) for s in seen if s.state == "LISTEN"}
    print("Ray node sockets (listening):", sorted(listening))
    names = {s.process for s in seen if s.state == "LISTEN"}
    assert {"gcs_server", "raylet"} <= names
    assert any(s.port == cluster.port and s.process == "gcs_server" for s in seen)
    outside = [s for s in seen if not s.loopback]
    assert not outside, f"sockets of the cluster off loopback: {outside}"


def test_a_killed_ray_worker_loses_only_its_job(cluster, local_offline, tmp_path):
    folder = tmp_path / "campaign"
    argv = campaign_argv(*OFFLINE, "--episodes", "3", "--backend", "ray", "--address",
                         cluster.address, "--jobs", "1", "--out", str(folder))  # fmt: skip
    proc = subprocess.Popen(argv, env=cluster.env, cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:

        def running_job():
            # a Ray worker's process title while it runs the actor's method
            return [
                p for p in descendants(cluster.process.pid)
                if cmdline(p).startswith("ray::CampaignWorker.run")
            ]  # fmt: skip

        (victim,) = wait_for(running_job, 240, "a Ray worker running a job")
        os.kill(victim, signal.SIGKILL)
        _, err = proc.communicate(timeout=600)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err[-3000:]
    found = results(folder)
    assert sorted(found) == [f"envelope-s{SEED}-0000{i}" for i in range(3)]
    retried = [r for r in found.values() if r["attempts"] == 2]
    assert len(retried) == 1, [(r["id"], r["attempts"]) for r in found.values()]
    assert "Ray actor died" in retried[0]["lost_attempts"][0]
    assert retried[0]["worker"]["pid"] != victim
    for name, result in found.items():
        assert result["status"] == "done"
        assert episodes(result) == episodes(local_offline[name]), name


def test_lockstep_graph_on_ray_equals_local(cluster, tmp_path):
    common = ("--preset", "envelope", "--seed", str(SEED), "--episodes", "1", "--engine",
              "graph", "--mode", "lockstep")  # fmt: skip
    local, remote = tmp_path / "local", tmp_path / "ray"
    done = run_campaign(cluster.env, *common, "--out", str(local))
    assert done.returncode == 0, done.stderr[-3000:]
    done = run_campaign(cluster.env, *common, "--backend", "ray", "--address", cluster.address,
                        "--jobs", "1", "--out", str(remote))  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    name = f"envelope-s{SEED}-00000"
    (a,), (b,) = results(local)[name]["episodes"], results(remote)[name]["episodes"]
    assert {k: a.get(k) for k in FIGURE_KEYS} == {k: b.get(k) for k in FIGURE_KEYS}
    # the recording came back from the worker's staging folder
    recording = remote / "recordings" / f"{name}.mcap"
    assert recording.stat().st_size > 10_000
    assert b["mcap"] == f"recordings/{name}.mcap"
