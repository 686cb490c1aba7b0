"""The shared memory of ROS participants in ``/dev/shm``: whose it is, and removing a dead one's.

Fast DDS keeps a segment per participant (``fastrtps_<16 characters>`` with its lock ``..._el``)
and a file per listening port (``fastrtps_port<N>``, its lock ``..._el`` or ``..._sl``, the mutex
``sem.fastrtps_port<N>_mutex``); LTTng-UST keeps wait files ``lttng-ust-wait-*``. A participant
that exits cleanly removes its own; one that is killed, or the last user of a port that goes away
without closing it, leaves them behind. ``fastdds shm clean`` removes only what has a free lock
file, so it misses the port files that have none, and it removes the dead files of every run on
the machine.

The bringup keeps to its own: it notes which entries each of its children holds (open or mapped,
:func:`held_names`) while they run, and after a child was killed or died it removes the entries
of that child's units that no live process holds any more (:func:`unit_entries`,
:func:`remove_unheld`). Since those notes are samples, it also removes the Fast DDS entries
that appeared while it ran and that nothing holds at its end (:func:`appeared_since`): they can
only be a dead participant's. A segment and its lock form one unit; a port, its locks and its
mutex another, and a port shared with a live participant (of this run or another) is left alone.
"""

from __future__ import annotations

import fcntl
import os
import re
import time
from collections.abc import Iterable
from pathlib import Path

SHM_DIR = Path("/dev/shm")
#: Name prefixes of the shared memory a ROS 2 participant creates (Fast DDS and LTTng-UST).
SHM_PREFIXES = ("fastrtps_", "sem.fastrtps_", "lttng-ust-wait-")
#: Name prefixes of the entries that belong to one participant or port (LTTng-UST's wait files
#: are the user's, shared by every traced process: never removed here).
FASTDDS_PREFIXES = ("fastrtps_", "sem.fastrtps_")

_PORT_FILE = re.compile(r"^(?:sem\.)?fastrtps_port(\d+)(?:_el|_sl|_mutex)?$")
LOCK_SUFFIXES = ("_el", "_sl")


def port_of(name: str) -> int | None:
    """The port number in the name of a Fast DDS port file, its lock or its mutex."""
    match = _PORT_FILE.match(name)
    return int(match.group(1)) if match else None


def unit_of(name: str) -> str:
    """The file set an entry belongs to: a segment or port with its lock files (and a port with
    its mutex) form one unit, named by the segment or port file."""
    port = port_of(name)
    if port is not None:
        return f"fastrtps_port{port}"
    for suffix in LOCK_SUFFIXES:
        if name.startswith("fastrtps_") and name.endswith(suffix):
            return name.removesuffix(suffix)
    return name


def shm_entries(shm_dir: Path = SHM_DIR) -> set[str]:
    """Names in ``shm_dir`` with one of :data:`SHM_PREFIXES`."""
    try:
        return {n for n in os.listdir(shm_dir) if n.startswith(SHM_PREFIXES)}
    except FileNotFoundError:
        return set()


def pids() -> list[int]:
    """Every process id in /proc (empty without /proc)."""
    try:
        return [int(entry) for entry in os.listdir("/proc") if entry.isdigit()]
    except FileNotFoundError:
        return []


def held_paths(pid: int, prefix: str) -> set[str]:
    """Paths under ``prefix`` that process ``pid`` has open or mapped (empty when it is gone)."""
    found = set()
    try:
        for fd in os.listdir(f"/proc/{pid}/fd"):
            try:
                target = os.readlink(f"/proc/{pid}/fd/{fd}")
            except OSError:
                continue
            if target.startswith(prefix):
                found.add(target)
        with open(f"/proc/{pid}/maps") as maps:
            for line in maps:
                parts = line.split(None, 5)
                if len(parts) == 6 and parts[5].startswith(prefix):
                    found.add(parts[5].rstrip("\n"))
    except OSError:
        pass
    return {p.removesuffix(" (deleted)") for p in found}


def held_names(pid: int, shm_dir: Path = SHM_DIR) -> set[str]:
    """The Fast DDS entries of ``shm_dir`` that process ``pid`` holds (names)."""
    prefix = str(shm_dir).rstrip("/") + "/"
    names = {p[len(prefix) :] for p in held_paths(pid, prefix)}
    return {n for n in names if n.startswith(FASTDDS_PREFIXES)}


def holders(shm_dir: Path = SHM_DIR, among: Iterable[int] | None = None) -> dict[str, set[int]]:
    """Entry name -> the processes (of ``among``, default every process) holding it."""
    prefix = str(shm_dir).rstrip("/") + "/"
    out: dict[str, set[int]] = {}
    for pid in sorted(among) if among is not None else pids():
        for path in held_paths(pid, prefix):
            out.setdefault(path[len(prefix) :], set()).add(pid)
    return out


def lock_is_held(path: Path) -> bool:
    """True when a live process holds the flock of ``path`` (Fast DDS's sign of life)."""
    try:
        with open(path, "rb") as f:
            try:
                fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                return True
            fcntl.flock(f, fcntl.LOCK_UN)
    except FileNotFoundError:
        return False
    return False


def unit_entries(names: Iterable[str], shm_dir: Path = SHM_DIR) -> set[str]:
    """The Fast DDS entries present in ``shm_dir`` whose unit is one of the units of ``names``."""
    wanted = {unit_of(n) for n in names if n.startswith(FASTDDS_PREFIXES)}
    return {n for n in shm_entries(shm_dir) if unit_of(n) in wanted}


def appeared_since(
    before: Iterable[str], min_age_s: float = 1.0, shm_dir: Path = SHM_DIR
) -> set[str]:
    """The Fast DDS entries of ``shm_dir`` not in ``before`` whose status last changed (ctime:
    created, or sized) at least ``min_age_s`` ago: a participant maps and locks its files within
    milliseconds of creating them, so an older one that no process holds is a dead one's."""
    known = set(before)
    now = time.time()
    found = set()
    for name in shm_entries(shm_dir) - known:
        if not name.startswith(FASTDDS_PREFIXES):
            continue
        try:
            created = (shm_dir / name).stat().st_ctime
        except FileNotFoundError:
            continue
        if now - created >= min_age_s:
            found.add(name)
    return found


def remove_unheld(
    entries: Iterable[str], shm_dir: Path = SHM_DIR, ignore_pids: Iterable[int] = ()
) -> tuple[list[str], dict[str, set[int]]]:
    """Remove those of ``entries`` whose unit no live process holds (open, mapped or locked).

    A process of ``ignore_pids`` that maps a file does not count as holding it: the caller, whose
    ROS context is shut down, may keep a dead peer's segment mapped until its last rcl handle is
    collected. Its own participant's lock still counts (a flock conflicts across descriptions).

    Returns the names removed and, for the entries kept because a live process still holds a
    file of their unit, those processes (empty when only its lock says so).
    """
    units: dict[str, list[str]] = {}
    for name in sorted(entries):
        units.setdefault(unit_of(name), []).append(name)
    if not units:
        return [], {}
    ignored = set(ignore_pids)
    busy: dict[str, set[int]] = {}
    for name, holding in holders(shm_dir, [p for p in pids() if p not in ignored]).items():
        busy.setdefault(unit_of(name), set()).update(holding)
    removed, kept = [], {}
    for unit, files in units.items():
        # the locks last: a participant that took the port since the scan holds its lock
        locked = any(lock_is_held(shm_dir / (unit + s)) for s in LOCK_SUFFIXES)
        if unit in busy or locked:
            kept.update({name: busy.get(unit, set()) for name in files})
            continue
        for name in files:
            try:
                (shm_dir / name).unlink()
            except FileNotFoundError:
                continue
            removed.append(name)
    return removed, kept
