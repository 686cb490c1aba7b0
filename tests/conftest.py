"""Test-session hygiene: an isolated ROS graph, logs apart, and nothing left behind.

Every session uses a ROS domain of its own (one no participant on this machine uses when the
session starts), the project's loopback transport (``lander_msgs_py.rosenv``: shared memory and
127.0.0.1 only, like every run) and a ROS log folder of its own. At the end it removes what it
created (that log folder and the shared memory of its participants, see ``tests/hygiene.py``)
and fails when something of the run is still there:
shared memory a process of the session still holds, the log folder, or pytest's temporary
folder after a passing run (``tmp_path_retention_policy = "failed"`` keeps only failed tests').
"""

from __future__ import annotations

import os
import shutil
import tempfile
import threading
from pathlib import Path

import pytest
from hygiene import ShmLedger, process_tree, unit_of

from lander_msgs_py import rosenv  # imports no rclpy

ROOT = Path(__file__).resolve().parents[1]
#: How often the shared memory of the session's processes is looked at while the tests run, s.
WATCH_PERIOD_S = 0.5

# Before anything imports rclpy: this session's own domain, loopback transport, own logs.
_OWN_LOG_DIR = "ROS_LOG_DIR" not in os.environ
if "ROS_DOMAIN_ID" not in os.environ:
    os.environ["ROS_DOMAIN_ID"] = str(rosenv.pick_domain_id(os.getpid()))
for _var in rosenv.PROFILE_VARS:
    os.environ.pop(_var, None)
os.environ.update(rosenv.transport_env())
if _OWN_LOG_DIR:
    os.environ["ROS_LOG_DIR"] = tempfile.mkdtemp(prefix="lander_test_ros_log_")
os.environ.setdefault("LANDER_CACHE_DIR", str(ROOT / "build" / "cache"))


class SessionHygiene:
    """What this session created outside its tests' own folders, and its removal."""

    def __init__(self) -> None:
        self.ledger = ShmLedger(int(os.environ["ROS_DOMAIN_ID"]))
        self.log_dir = Path(os.environ["ROS_LOG_DIR"]) if _OWN_LOG_DIR else None
        self.temp_roots = set(os.listdir(tempfile.gettempdir()))
        self.basetemp: Path | None = None
        self.removed: list[str] = []
        self.left: list[str] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._watch, name="shm-watch", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def _watch(self) -> None:
        while not self._stop.wait(WATCH_PERIOD_S):
            self.ledger.watch()

    def finish(self, *, passed: bool, given_basetemp: bool) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join()
        me = os.getpid()
        removed, kept = self.ledger.clean()
        shm = self.ledger.shm_dir
        self.removed += [str(shm / name) for name in removed]
        ours = process_tree(me)
        still_held: dict[str, list[str]] = {}
        for name, pids in sorted(kept.items()):
            if name.startswith("lttng-ust-wait-") and pids == {me}:
                # LTTng-UST maps its wait file for the life of the process: nothing waits on it
                # after this process, and it can be removed while mapped.
                (shm / name).unlink(missing_ok=True)
                self.removed.append(str(shm / name))
            elif pids & ours:
                still_held.setdefault(unit_of(name), []).append(name)
        for names in still_held.values():
            pids = sorted(kept[names[0]])
            self.left.append(f"{shm}: {', '.join(names)} (held by process {pids} of this run)")
        if self.log_dir is not None:
            shutil.rmtree(self.log_dir, ignore_errors=True)
            if self.log_dir.exists():
                self.left.append(str(self.log_dir))
            else:
                self.removed.append(str(self.log_dir))
        if self.basetemp is not None and passed and not given_basetemp:
            if self.basetemp.exists():
                self.left.append(f"{self.basetemp} (pytest kept the temporary folder)")
            root = self.basetemp.parent
            if root.name not in self.temp_roots and root.is_dir() and not any(root.iterdir()):
                root.rmdir()  # created by this session, empty again
                self.removed.append(str(root))


_HYGIENE = SessionHygiene()


def pytest_sessionstart(session):
    _HYGIENE.start()


@pytest.fixture(scope="session", autouse=True)
def _note_basetemp(tmp_path_factory):
    """pytest's temporary folder of this session, for the check at its end."""
    _HYGIENE.basetemp = tmp_path_factory.getbasetemp()


@pytest.hookimpl(trylast=True)  # after pytest removed its temporary folder
def pytest_sessionfinish(session, exitstatus):
    _HYGIENE.finish(
        passed=exitstatus == 0, given_basetemp=session.config.option.basetemp is not None
    )
    if _HYGIENE.left and session.exitstatus == pytest.ExitCode.OK:
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


def pytest_terminal_summary(terminalreporter):
    if _HYGIENE.removed:
        terminalreporter.write_line(
            f"hygiene: removed {len(_HYGIENE.removed)} entries this session created: "
            + ", ".join(_HYGIENE.removed)
        )
    for item in _HYGIENE.left:
        terminalreporter.write_line(f"hygiene: FAILED, left behind: {item}", red=True)


@pytest.fixture
def child_env(tmp_path):
    """Environment for a process a test starts on this session's domain."""
    from lander_msgs_py.rosenv import child_env as make_env

    return make_env(domain_id=int(os.environ["ROS_DOMAIN_ID"]), log_dir=tmp_path / "ros_log")
