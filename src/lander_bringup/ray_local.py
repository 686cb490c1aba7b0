"""A one-machine Ray cluster on loopback, for the tests and the benchmarks.

``ray start --head --block`` in the foreground of a process this module starts, so every
process of the cluster descends from it and is stopped by its id, never by name (``ray stop``
kills every Ray process of the machine, a neighbour's included):

- ``--node-ip-address 127.0.0.1`` alone is not enough in Ray 2.60: it replaces a loopback
  address by the machine's external one (``services.resolve_ip_for_localhost``). With
  ``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0`` Ray keeps the single-machine address 127.0.0.1 and
  binds and announces only loopback addresses;
- token authentication on (``RAY_AUTH_MODE=token``, a fresh random ``RAY_AUTH_TOKEN``, given to
  the cluster and to every driver through :attr:`LocalRayCluster.env`);
- its temporary folder short, under ``/tmp`` (Unix socket paths must stay under ~107 bytes).

:meth:`LocalRayCluster.stop` sends SIGTERM to the head process, waits, then kills by id whatever
of the cluster is left and returns those processes, so a caller can fail on them.
"""

from __future__ import annotations

import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from lander_bringup.processes import _die_with_parent

#: The environment that keeps a one-machine Ray cluster on loopback with token authentication.
LOOPBACK_ENV = {"RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0", "RAY_AUTH_MODE": "token",
                "RAY_USAGE_STATS_ENABLED": "0"}  # fmt: skip
START_TIMEOUT_S = 90.0
STOP_TIMEOUT_S = 40.0


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def children(pid: int) -> list[int]:
    out = []
    try:
        tasks = os.listdir(f"/proc/{pid}/task")
    except OSError:
        return out
    for task in tasks:
        try:
            text = Path(f"/proc/{pid}/task/{task}/children").read_text()
        except OSError:
            continue
        out += [int(c) for c in text.split()]
    return out


def descendants(pid: int) -> list[int]:
    out, todo = [], children(pid)
    while todo:
        child = todo.pop()
        out.append(child)
        todo += children(child)
    return out


def cmdline(pid: int) -> str:
    try:
        raw = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return ""
    return raw.replace(b"\0", b" ").decode(errors="replace").strip()


@dataclass(frozen=True)
class Socket:
    proto: str  # tcp, tcp6, udp, udp6
    address: str
    port: int
    state: str  # LISTEN, ESTABLISHED, ... (udp: UNCONN)
    pid: int
    process: str

    @property
    def loopback(self) -> bool:
        return (
            self.address.startswith("127.")
            or self.address in ("::1", "::ffff:127.0.0.1")
            or (self.address.startswith("::ffff:127."))
        )


_TCP_STATES = {"0A": "LISTEN", "01": "ESTABLISHED", "07": "UNCONN"}


def _hex_address(text: str) -> tuple[str, int]:
    host, port = text.split(":")
    raw = bytes.fromhex(host)
    if len(raw) == 4:
        address = socket.inet_ntop(socket.AF_INET, raw[::-1])
    else:
        words = [raw[i : i + 4][::-1] for i in range(0, 16, 4)]
        address = socket.inet_ntop(socket.AF_INET6, b"".join(words))
    return address, int(port, 16)


def socket_table(pids: list[int]) -> list[Socket]:
    """The TCP and UDP sockets the processes ``pids`` hold (from /proc)."""
    inode_owner: dict[str, int] = {}
    for pid in pids:
        try:
            fds = os.listdir(f"/proc/{pid}/fd")
        except OSError:
            continue
        for fd in fds:
            try:
                target = os.readlink(f"/proc/{pid}/fd/{fd}")
            except OSError:
                continue
            if target.startswith("socket:["):
                inode_owner[target[8:-1]] = pid
    out = []
    for proto in ("tcp", "tcp6", "udp", "udp6"):
        try:
            lines = Path(f"/proc/net/{proto}").read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            parts = line.split()
            inode = parts[9]
            if inode not in inode_owner:
                continue
            address, port = _hex_address(parts[1])
            pid = inode_owner[inode]
            state = _TCP_STATES.get(parts[3], parts[3]) if proto.startswith("tcp") else "UNCONN"
            name = cmdline(pid).split(" ")[0].rsplit("/", 1)[-1]
            out.append(Socket(proto, address, port, state, pid, name))
    return out


class LocalRayCluster:
    """A head node on loopback with ``num_cpus`` CPUs (see the module docstring)."""

    def __init__(self, *, num_cpus: int = 2, base_env: dict[str, str] | None = None,
                 object_store_mb: int = 200) -> None:  # fmt: skip
        self.temp_dir = Path(tempfile.mkdtemp(prefix="lr", dir="/tmp"))
        self.port = free_port()
        self.address = f"127.0.0.1:{self.port}"
        self.env = dict(os.environ if base_env is None else base_env)
        self.env.update(LOOPBACK_ENV)
        self.env["RAY_AUTH_TOKEN"] = secrets.token_hex(32)
        ray = str(Path(sys.executable).with_name("ray"))
        argv = [
            ray, "start", "--head", "--block", "--node-ip-address", "127.0.0.1",
            "--port", str(self.port), "--num-cpus", str(num_cpus),
            "--temp-dir", str(self.temp_dir), "--include-dashboard=false",
            "--disable-usage-stats", "--object-store-memory", str(object_store_mb * 1024 * 1024),
        ]  # fmt: skip
        self.log_path = self.temp_dir / "head.log"
        self._log = self.log_path.open("wb")
        self.process = subprocess.Popen(
            argv, env=self.env, stdout=self._log, stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL, preexec_fn=_die_with_parent,
        )  # fmt: skip
        self._seen: dict[int, str] = {}  # pid -> start time, so a reused id is never killed
        try:
            self._wait_started()
        except BaseException:
            self.stop()
            raise

    def _wait_started(self) -> None:
        deadline = time.monotonic() + START_TIMEOUT_S
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise RuntimeError(f"ray start exited ({self.process.returncode}):\n{self.log()}")
            if "Ray runtime started" in self.log():
                return
            time.sleep(0.2)
        raise RuntimeError(f"the Ray head did not start in {START_TIMEOUT_S:g} s:\n{self.log()}")

    def log(self) -> str:
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""

    def pids(self) -> list[int]:
        """The processes of the cluster now (the head process and its descendants)."""
        pids = [self.process.pid, *descendants(self.process.pid)]
        for pid in pids:
            self._seen.setdefault(pid, _start_time(pid))
        return pids

    def sockets(self) -> list[Socket]:
        return socket_table(self.pids())

    def stop(self) -> list[str]:
        """Stop the cluster; returns the processes that had to be killed after the timeout."""
        self.pids()
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(timeout=STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                pass
        deadline = time.monotonic() + 5.0
        alive = [p for p, start in self._seen.items() if _alive(p, start)]
        while alive and time.monotonic() < deadline:
            time.sleep(0.2)
            alive = [p for p in alive if _alive(p, self._seen[p])]
        left = [f"{p} {cmdline(p)[:120]}" for p in alive]
        for pid in alive:
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait(timeout=5.0)
        self._log.close()
        shutil.rmtree(self.temp_dir, ignore_errors=True)
        return left

    def __enter__(self) -> LocalRayCluster:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def _stat(pid: int) -> list[str]:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return []


def _start_time(pid: int) -> str:
    fields = _stat(pid)
    return fields[19] if len(fields) > 19 else ""


def _alive(pid: int, start_time: str) -> bool:
    """Still running, and still the process that had this id when it was seen."""
    fields = _stat(pid)
    return bool(fields) and fields[0] != "Z" and fields[19] == start_time
