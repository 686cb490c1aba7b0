"""What a test session leaves on the machine, and the clean-up of what it created itself.

What the entries are and whose they are: :mod:`lander_bringup.shm` (the bringup removes a
killed child's with the same rules).

:class:`ShmLedger` keeps to this session's own files. An entry is this session's when it
appeared after the session started and either

- a process of the session (the test process or one of its descendants) was seen holding it,
  or another file of its unit (a segment and its lock; a port, its locks and its mutex), open
  or mapped: :meth:`ShmLedger.watch` looks while the tests run, or
- it is a port file of the session's ROS domain: the RTPS default port mapping derives every
  port from the domain, ``7400 + 250 domain + offset`` with offsets below 250.

:meth:`ShmLedger.clean` removes those of them whose unit no live process holds (open, mapped or
locked). Fast DDS also hands out ports from 7000 up to participants of every domain, first free
first; those are this session's only while one of its processes was seen holding them.
"""

from __future__ import annotations

import os
from pathlib import Path

from lander_bringup.shm import (
    SHM_DIR,
    SHM_PREFIXES,
    held_paths,
    holders,
    lock_is_held,
    pids,
    port_of,
    remove_unheld,
    shm_entries,
    unit_of,
)

__all__ = [
    "SHM_DIR", "SHM_PREFIXES", "ShmLedger", "domain_of_port", "held_paths", "holders",
    "lock_is_held", "port_of", "process_tree", "shm_entries", "unit_of",
]  # fmt: skip

#: RTPS port mapping: port base PB and domain gain DG.
RTPS_PORT_BASE, RTPS_DOMAIN_GAIN = 7400, 250


def domain_of_port(port: int) -> int | None:
    """The ROS domain an RTPS port belongs to (None below the port base)."""
    if port < RTPS_PORT_BASE:
        return None
    return (port - RTPS_PORT_BASE) // RTPS_DOMAIN_GAIN


def _parent(pid: int) -> int | None:
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return int(text.rsplit(")", 1)[1].split()[1])


def process_tree(root_pid: int) -> set[int]:
    """``root_pid`` and every live descendant of it."""
    children: dict[int, list[int]] = {}
    for pid in pids():
        parent = _parent(pid)
        if parent is not None:
            children.setdefault(parent, []).append(pid)
    tree, todo = set(), [root_pid]
    while todo:
        pid = todo.pop()
        if pid not in tree:
            tree.add(pid)
            todo += children.get(pid, [])
    return tree


class ShmLedger:
    """The shared memory one test session creates (see the module docstring)."""

    def __init__(self, domain_id: int, root_pid: int | None = None, shm_dir: Path = SHM_DIR):
        self.domain_id = domain_id
        self.root_pid = os.getpid() if root_pid is None else root_pid
        self.shm_dir = Path(shm_dir)
        self.before = shm_entries(self.shm_dir)
        self.seen: set[str] = set()  # new entries a process of the session was seen holding

    def new(self) -> set[str]:
        return shm_entries(self.shm_dir) - self.before

    def watch(self) -> None:
        """Note the new entries a process of this session holds now."""
        new = self.new()
        if new:
            held = holders(self.shm_dir, process_tree(self.root_pid))
            self.seen |= new & set(held)

    def ours(self) -> set[str]:
        """The new entries that belong to this session (with the rest of their unit)."""
        seen_units = {unit_of(name) for name in self.seen}
        ours = set()
        for name in self.new():
            port = port_of(name)
            if unit_of(name) in seen_units or (
                port is not None and domain_of_port(port) == self.domain_id
            ):
                ours.add(name)
        return ours

    def clean(self) -> tuple[list[str], dict[str, set[int]]]:
        """Remove this session's entries whose unit nothing holds any more.

        Returns the removed names and, for the entries kept because a live process still holds
        a file of their unit, those processes.
        """
        self.watch()
        return remove_unheld(self.ours(), self.shm_dir)
