"""Child processes of a run: started with the run's environment, stopped cleanly, never orphaned.

Each child gets the run's ``ROS_DOMAIN_ID``, LOCALHOST discovery and its own log folder. On Linux
a child is also asked to receive SIGTERM if the process that started it dies (``PR_SET_PDEATHSIG``),
so even a ``kill -9`` of the bringup leaves no node running.

A child that stops before the group stops it is *lost*: killed on purpose
(:meth:`ProcessGroup.kill`, a fault), or dead by itself; :meth:`ProcessGroup.newly_lost` names
each once. While the children run, the group notes the shared memory each one holds
(:meth:`ProcessGroup.note_shm`); after the stop it removes what of that no live process holds any
more (:meth:`ProcessGroup.clean_shm`, :mod:`lander_bringup.shm`): a lost child's, a SIGKILLed
one's, and a child's that stopped on request but crashed on the way out (on a loaded machine a
node's shutdown was seen to leave its participant's files behind).
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from lander_bringup import shm

_PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:  # runs in the child between fork and exec
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    except OSError:
        pass


@dataclass
class Child:
    name: str
    argv: list[str]
    log_path: Path
    process: subprocess.Popen | None = None
    _log: object = field(default=None, repr=False)
    shm: set[str] = field(default_factory=set)  # shared memory entries seen held by it
    killed_by: str = ""  # the fault that killed it on purpose ("": none)
    lost: bool = False  # stopped before the group stopped it (killed on purpose, or died)
    reported: bool = False  # named by ProcessGroup.newly_lost already
    stopping: bool = False  # ProcessGroup.stop asked it to stop
    forced: bool = False  # SIGKILLed by ProcessGroup.stop after it did not stop in time

    @property
    def running(self) -> bool:
        return self.process is not None and self.process.poll() is None

    @property
    def returncode(self) -> int | None:
        return None if self.process is None else self.process.poll()

    @property
    def exit_text(self) -> str:
        """How it ended, in words (``killed by SIGKILL``, ``exited with code 1``)."""
        code = self.returncode
        if code is None:
            return "running"
        if code < 0:
            try:
                name = signal.Signals(-code).name
            except ValueError:
                name = f"signal {-code}"
            return f"killed by {name}"
        return f"exited with code {code}"

    def tail(self, lines: int = 20) -> str:
        try:
            return "\n".join(self.log_path.read_text(errors="replace").splitlines()[-lines:])
        except OSError:
            return ""


class ProcessGroup:
    """The children of one run. Use as a context manager: leaving it stops every child."""

    def __init__(self, env: dict[str, str], log_dir: Path) -> None:
        self.env = env
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.children: list[Child] = []
        self._shm_before = shm.shm_entries()  # what the run's participants did not create

    def start(
        self,
        name: str,
        module: str,
        ros_args: list[str] | None = None,
        args: list[str] | None = None,
    ) -> Child:
        argv = [sys.executable, "-m", module, *(args or [])]
        if ros_args:
            argv += ["--ros-args", *ros_args]
        child = Child(name, argv, self.log_dir / f"{name}.log")
        child._log = child.log_path.open("wb")
        child.process = subprocess.Popen(
            argv,
            env=self.env,
            stdout=child._log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            preexec_fn=_die_with_parent if os.name == "posix" else None,
        )
        self.children.append(child)
        return child

    def child(self, name: str) -> Child | None:
        return next((c for c in self.children if c.name == name), None)

    def check_alive(self) -> None:
        """Raise ``RuntimeError`` naming a child that exited, with the end of its log."""
        for child in self.children:
            if not child.running:
                child.lost = True
                raise RuntimeError(f"{child.name} {child.exit_text}:\n{child.tail()}")

    def newly_lost(self) -> list[Child]:
        """The children that stopped since the last call (killed on purpose, or died)."""
        out = []
        for child in self.children:
            if not child.running and not child.reported and not child.stopping:
                child.lost = child.reported = True
                out.append(child)
        return out

    def kill(self, name: str, cause: str) -> Child | None:
        """SIGKILL child ``name`` on purpose (``cause``: the fault); returns it (None: no such
        child, or it had stopped already). Its shared memory is noted first."""
        child = self.child(name)
        if child is None or not child.running:
            return None
        child.shm |= shm.held_names(child.process.pid)
        child.killed_by = cause
        child.process.kill()
        _wait(child.process, 5.0)
        return child

    def note_shm(self) -> None:
        """Note the shared memory every running child holds now."""
        for child in self.children:
            if child.running:
                child.shm |= shm.held_names(child.process.pid)

    def clean_shm(self, also: Iterable[str] = ()) -> tuple[list[str], dict[str, set[int]]]:
        """After :meth:`stop`: remove the shared memory any child was seen holding, and ``also``
        (the starting process's own), that no live process holds; the removed names and those
        kept. A child that closed its participant cleanly left none of it, so what is found is
        what a lost, SIGKILLed or crashed child left behind.

        The notes are samples, so the Fast DDS entries that appeared while the group lived and
        that no live process holds now are removed too (:func:`shm.appeared_since`): a dead
        participant's, whichever run it was in, since nothing can use them any more. The
        starting process's own mappings do not count: its ROS context is shut down by then, and
        a peer's segment it still maps (until its last handle is collected) serves no one."""
        noted: set[str] = set(also)
        for child in self.children:
            noted |= child.shm
        entries = shm.unit_entries(noted) | shm.appeared_since(self._shm_before)
        return shm.remove_unheld(entries, ignore_pids=[os.getpid()])

    def stop(self, timeout_s: float = 10.0, order: list[str] | None = None) -> None:
        """SIGINT each child (in ``order`` first, then the rest), wait, then SIGKILL stragglers."""
        names = order or []
        ordered = [c for n in names for c in self.children if c.name == n]
        ordered += [c for c in self.children if c not in ordered]
        for child in ordered:
            if not child.running:
                child.lost = True  # it had stopped before it was asked to
            else:
                child.stopping = True
        for child in ordered:
            if child.running:
                child.shm |= shm.held_names(child.process.pid)
                child.process.send_signal(signal.SIGINT)
                _wait(child.process, timeout_s)
        for child in ordered:
            if child.running:
                child.forced = True
                child.process.kill()
                _wait(child.process, 5.0)
            if child._log is not None:
                child._log.close()
                child._log = None

    def __enter__(self) -> ProcessGroup:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def _wait(process: subprocess.Popen, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
