"""The machine's socket table (``/proc/net/{udp,udp6,tcp,tcp6}``) matched to processes through
their open files (``/proc/PID/fd``): which addresses the processes of a run are bound to."""

from __future__ import annotations

import ipaddress
import os
import socket
from dataclasses import dataclass
from pathlib import Path

TABLES = ("udp", "udp6", "tcp", "tcp6")


@dataclass(frozen=True)
class Socket:
    pid: int
    table: str  # udp, udp6, tcp or tcp6
    local: tuple[str, int]
    remote: tuple[str, int]

    @property
    def loopback(self) -> bool:
        """Bound to a loopback address, and connected (if at all) to one."""
        return _is_loopback(self.local[0]) and (
            self.remote[1] == 0
            and ipaddress.ip_address(self.remote[0]).is_unspecified
            or _is_loopback(self.remote[0])
        )


def _is_loopback(address: str) -> bool:
    ip = ipaddress.ip_address(address)
    mapped = getattr(ip, "ipv4_mapped", None)
    return (mapped or ip).is_loopback


def _address(field: str, v6: bool) -> tuple[str, int]:
    hex_ip, hex_port = field.split(":")
    raw = bytes.fromhex(hex_ip)
    if v6:  # four 32-bit words, each in host (little-endian) order
        raw = b"".join(raw[i : i + 4][::-1] for i in range(0, 16, 4))
        return socket.inet_ntop(socket.AF_INET6, raw), int(hex_port, 16)
    return socket.inet_ntop(socket.AF_INET, raw[::-1]), int(hex_port, 16)


def table(proc: Path = Path("/proc")) -> dict[int, tuple[str, tuple[str, int], tuple[str, int]]]:
    """Every socket of this network namespace by inode: (table, local, remote)."""
    out = {}
    for name in TABLES:
        try:
            lines = (proc / "net" / name).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            fields = line.split()
            v6 = name.endswith("6")
            out[int(fields[9])] = (name, _address(fields[1], v6), _address(fields[2], v6))
    return out


def socket_inodes(pid: int, proc: Path = Path("/proc")) -> set[int]:
    """Inodes of the sockets a process holds open (empty once it has exited)."""
    found = set()
    try:
        fds = os.listdir(proc / str(pid) / "fd")
    except OSError:
        return found
    for fd in fds:
        try:
            link = os.readlink(proc / str(pid) / "fd" / fd)
        except OSError:
            continue
        if link.startswith("socket:["):
            found.add(int(link[8:-1]))
    return found


def sockets_of(pids, proc: Path = Path("/proc")) -> list[Socket]:
    """The IP sockets the processes ``pids`` hold, from the socket table."""
    known = table(proc)
    out = []
    for pid in pids:
        for inode in socket_inodes(pid, proc):
            if inode in known:
                name, local, remote = known[inode]
                out.append(Socket(pid, name, local, remote))
    return out


def children(pid: int, proc: Path = Path("/proc")) -> list[int]:
    """Direct children of a process (Linux: /proc/PID/task/*/children)."""
    out: list[int] = []
    for task in (proc / str(pid) / "task").glob("*"):
        try:
            out += [int(c) for c in (task / "children").read_text().split()]
        except OSError:
            continue
    return out
