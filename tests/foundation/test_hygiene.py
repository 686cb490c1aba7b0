"""The session's clean-up keeps to what the session created (tests/hygiene.py)."""

from __future__ import annotations

import fcntl
import os
import subprocess
import sys

import pytest
from hygiene import ShmLedger, domain_of_port, port_of, process_tree, unit_of

pytestmark = pytest.mark.pure

HOLD_OPEN = "import sys, time; f = open(sys.argv[1]); print('open', flush=True); time.sleep(60)"


@pytest.mark.parametrize(
    ("port", "domain"),
    [
        (7400, 0),  # domain 0, discovery multicast: PB + DG * 0 + d0
        (7411, 0),  # domain 0, user unicast of participant 0: PB + d3
        (7400 + 250 * 69 + 10 + 2 * 0 + 1, 69),  # 24661
        (7400 + 250 * 69 + 10 + 2 * 3, 69),  # domain 69, discovery unicast of participant 3
        (7400 + 250 * 70 - 1, 69),
        (7400 + 250 * 70, 70),
        (7000, None),  # below the port base: no domain
    ],
)
def test_ports_map_to_their_rtps_domain(port, domain):
    assert domain_of_port(port) == domain


@pytest.mark.parametrize(
    ("name", "port"),
    [
        ("fastrtps_port24661", 24661),
        ("fastrtps_port24661_el", 24661),
        ("fastrtps_port7000_sl", 7000),
        ("sem.fastrtps_port24661_mutex", 24661),
        ("fastrtps_0123456789abcdef", None),
        ("fastrtps_0123456789abcdef_el", None),
        ("lttng-ust-wait-6", None),
    ],
)
def test_port_numbers_are_read_from_fast_dds_file_names(name, port):
    assert port_of(name) == port


def test_the_process_tree_holds_this_process_and_its_children():
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        tree = process_tree(os.getpid())
        assert {os.getpid(), child.pid} <= tree
        assert os.getppid() not in tree
    finally:
        child.kill()
        child.wait()


def test_clean_removes_only_new_entries_of_this_session_that_nothing_holds(tmp_path):
    shm = tmp_path / "shm"
    shm.mkdir()
    domain, other = 69, 12
    mine = 7400 + 250 * domain + 11
    (shm / f"fastrtps_port{mine}").write_bytes(b"")  # there before the session: never touched
    ledger = ShmLedger(domain, shm_dir=shm)

    # port files of the session's domain: its own, whoever made them
    (shm / f"fastrtps_port{mine + 2}").write_bytes(b"")
    (shm / f"sem.fastrtps_port{mine + 2}_mutex").write_bytes(b"")
    # a port of another domain and a segment nobody of the session held: another run's
    foreign = [f"fastrtps_port{7400 + 250 * other + 11}", "fastrtps_ffffffffffffffff"]
    for name in foreign:
        (shm / name).write_bytes(b"")
    # a segment held by a child process of the session, which then dies (as a killed node)
    segment = "fastrtps_0123456789abcdef"
    for name in (segment, segment + "_el"):
        (shm / name).write_bytes(b"")
    child = subprocess.Popen(
        [sys.executable, "-c", HOLD_OPEN, str(shm / segment)], stdout=subprocess.PIPE, text=True
    )
    assert child.stdout.readline() == "open\n"
    ledger.watch()
    child.kill()
    child.wait()
    # still in use by this process: an open port file (its mutex is unused, but of the same
    # port), a held port lock
    for name in (f"fastrtps_port{mine + 4}", f"sem.fastrtps_port{mine + 4}_mutex"):
        (shm / name).write_bytes(b"")
    held_open = open(shm / f"fastrtps_port{mine + 4}", "rb")
    (shm / f"fastrtps_port{mine + 6}_el").write_bytes(b"")
    held_lock = open(shm / f"fastrtps_port{mine + 6}_el", "rb")
    fcntl.flock(held_lock, fcntl.LOCK_EX)
    try:
        assert segment in ledger.seen  # its lock was not held, but it is the segment's
        removed, kept = ledger.clean()
    finally:
        held_open.close()
        held_lock.close()

    assert sorted(removed) == sorted(
        [f"fastrtps_port{mine + 2}", f"sem.fastrtps_port{mine + 2}_mutex", segment, segment + "_el"]
    )
    assert kept == {
        f"fastrtps_port{mine + 4}": {os.getpid()},
        f"sem.fastrtps_port{mine + 4}_mutex": {os.getpid()},
        f"fastrtps_port{mine + 6}_el": {os.getpid()},
    }
    left = set(os.listdir(shm))
    assert f"fastrtps_port{mine}" in left
    assert set(foreign) <= left
    assert left == {f"fastrtps_port{mine}", *foreign, *kept}


@pytest.mark.parametrize(
    ("name", "unit"),
    [
        ("fastrtps_0123456789abcdef_el", "fastrtps_0123456789abcdef"),
        ("fastrtps_0123456789abcdef", "fastrtps_0123456789abcdef"),
        ("sem.fastrtps_port24661_mutex", "fastrtps_port24661"),
        ("fastrtps_port24661_sl", "fastrtps_port24661"),
        ("lttng-ust-wait-6-0", "lttng-ust-wait-6-0"),
    ],
)
def test_a_segment_or_port_and_its_locks_are_one_unit(name, unit):
    assert unit_of(name) == unit


def test_the_entries_that_appeared_are_the_new_fast_dds_ones_old_enough(tmp_path):
    from lander_bringup import shm

    (tmp_path / "fastrtps_port7411").write_bytes(b"")  # there before
    before = shm.shm_entries(tmp_path)
    new = [
        "fastrtps_0123456789abcdef",
        "fastrtps_0123456789abcdef_el",
        "sem.fastrtps_port7413_mutex",
    ]
    for name in [*new, "lttng-ust-wait-6-0", "unrelated"]:  # the user's wait file, not DDS's
        (tmp_path / name).write_bytes(b"")
    assert shm.appeared_since(before, min_age_s=0.0, shm_dir=tmp_path) == set(new)
    # made just now: a live participant may not have mapped or locked them yet
    assert shm.appeared_since(before, min_age_s=3600.0, shm_dir=tmp_path) == set()


def test_the_caller_mapping_a_dead_peers_segment_does_not_keep_it_but_its_own_lock_does(tmp_path):
    import mmap

    from lander_bringup import shm

    dead, mine = "fastrtps_00000000000000aa", "fastrtps_00000000000000bb"
    for name in (dead, dead + "_el", mine, mine + "_el"):
        (tmp_path / name).write_bytes(b"\0" * mmap.PAGESIZE)
    with open(tmp_path / dead, "r+b") as seg, open(tmp_path / (mine + "_el"), "rb") as lock:
        mapped = mmap.mmap(seg.fileno(), mmap.PAGESIZE)  # as a peer's segment stays mapped
        fcntl.flock(lock, fcntl.LOCK_EX)  # this process's own participant, alive
        try:
            units = [dead, dead + "_el", mine, mine + "_el"]
            removed, kept = shm.remove_unheld(units, tmp_path)
            assert removed == [] and kept[dead] == {os.getpid()}
            removed, kept = shm.remove_unheld(units, tmp_path, ignore_pids=[os.getpid()])
        finally:
            mapped.close()
    assert sorted(removed) == [dead, dead + "_el"]
    assert kept == {mine: set(), mine + "_el": set()}  # kept by its lock alone
    assert sorted(os.listdir(tmp_path)) == [mine, mine + "_el"]
