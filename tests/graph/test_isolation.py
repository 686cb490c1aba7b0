"""No one else in the graph: a run binds loopback only, and its domain is one nobody uses.

The socket check reads the machine's socket table (``/proc/net/{udp,udp6,tcp,tcp6}``) and
matches it to the run's processes (``run_all.py`` and its children: the four nodes and the
standard-message bridge) through their open
files, over the whole run, sampled every 0.2 s. A socket bound to 127.0.0.1 can only send to
loopback addresses, so no traffic of the run leaves the machine.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from socket_table import children, sockets_of

from lander_msgs_py import rosenv

pytestmark = [
    pytest.mark.graph,
    pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc"),
]

ROOT = Path(__file__).resolve().parents[2]
RUN_ALL = ROOT / "bringup" / "run_all.py"
#: Longest wall time of the run, s.
RUN_TIMEOUT_S = 150.0
#: How often the run's sockets are sampled, s.
SAMPLE_PERIOD_S = 0.2


def test_every_socket_of_a_run_is_bound_to_loopback(tmp_path, child_env):
    record = tmp_path / "run.mcap"
    argv = [
        sys.executable, str(RUN_ALL), "--domain-id", child_env["ROS_DOMAIN_ID"],
        "--scenario", "table2-1", "--mode", "lockstep", "--episodes", "1",
        "--record", str(record), "--quiet",
    ]  # fmt: skip
    proc = subprocess.Popen(
        argv, env=child_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    seen = {}
    pids: set[int] = set()
    try:
        deadline = time.monotonic() + RUN_TIMEOUT_S
        while proc.poll() is None:
            assert time.monotonic() < deadline, "run_all did not finish"
            run = [proc.pid, *children(proc.pid)]
            pids.update(run)
            for s in sockets_of(run):
                seen[(s.pid, s.table, s.local, s.remote)] = s
            time.sleep(SAMPLE_PERIOD_S)
        output = proc.stdout.read()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
    assert proc.returncode == 0, output
    assert "loopback only" in output
    # the four nodes, the bridge and run_all itself were seen holding sockets
    holders = {s.pid for s in seen.values()}
    assert len(pids) == 6 and holders == pids, (sorted(pids), sorted(holders))
    outside = sorted({(s.table, s.local, s.remote) for s in seen.values() if not s.loopback})
    assert not outside, f"sockets outside loopback: {outside}"
    assert any(s.table.startswith("udp") for s in seen.values())


PARTICIPANT = textwrap.dedent(
    """
    import sys, rclpy
    rclpy.init()
    node = rclpy.create_node("someone_else")
    print("up", flush=True)
    try:
        rclpy.spin(node)
    except BaseException:
        pass
    """
)


def _wait(predicate, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.1)
    return predicate()


def test_a_domain_with_a_live_participant_is_not_picked(tmp_path):
    domain = rosenv.pick_domain_id(seed=60)
    env = rosenv.child_env(domain_id=domain, log_dir=tmp_path / "log")
    other = subprocess.Popen(
        [sys.executable, "-c", PARTICIPANT], env=env, stdout=subprocess.PIPE, text=True
    )
    try:
        assert other.stdout.readline().strip() == "up"
        assert _wait(lambda: domain in rosenv.domains_in_use(), 30.0), "participant not seen"
        seed = domain - 1  # the seed whose first candidate is this domain
        assert rosenv.pick_domain_id(seed=seed) != domain
        with rosenv.reserve_domain(seed=seed) as reservation:
            assert reservation.domain_id != domain
    finally:
        other.terminate()
        try:
            other.wait(timeout=20)
        except subprocess.TimeoutExpired:  # Fast DDS may hang in its teardown: not the subject
            other.kill()
            other.wait()
    # once it has gone, the domain is free again
    assert _wait(lambda: domain not in rosenv.domains_in_use(), 30.0)
