"""The environment every process of the project runs in: isolated, local and logged apart.

- Transport: loopback and shared memory only. ``config/fastdds/loopback.xml`` is the default
  Fast DDS profile (``FASTRTPS_DEFAULT_PROFILES_FILE`` and ``FASTDDS_DEFAULT_PROFILES_FILE``)
  and ``ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT`` leaves the transport to it (the file says
  why not LOCALHOST). No socket is bound outside 127.0.0.1, so nothing is sent elsewhere. A run
  started with ``network=True`` (``run_all.py --network``) uses Fast DDS's own transport and
  discovery on the local subnet instead, deliberately.
- ``ROS_DOMAIN_ID``: a run-specific domain, one that no participant on this machine uses
  (:func:`reserve_domain`), so two runs on one machine never cross;
- ``ROS_LOG_DIR``: the run's own log folder.

A node started by hand (:func:`apply_defaults`) keeps whatever the environment already says
about transport, discovery and logs; only what is unset gets the project's default.

The run token: ``run_all.py`` generates one per run (:func:`new_run_token`) and passes it to its
nodes as the parameter ``run_token`` (``config/nodes/run.yaml``); the guidance and the simulator
then refuse a plan or reset request that does not carry it (:func:`token_refusal`), so a stray
participant (another run on a domain it should not share) cannot end an episode. A node started
by hand has no token and serves every request, as before. The token travels in the nodes'
command lines: it keeps strays out, not a user of this machine who reads them.
"""

from __future__ import annotations

import hmac
import os
import random
import secrets
import socket
import tempfile
from collections.abc import Iterable, Mapping
from pathlib import Path

from lander_core.files import CONFIG_DIR

#: Domain IDs the project picks from: 1-101 keep clear of the ephemeral port range.
DOMAIN_RANGE = range(1, 102)

#: Variables the ROS wheels' bootstrapper sets for the current interpreter; a child started with
#: them copied would skip its own bootstrap, so they are dropped from a child's environment.
_BOOTSTRAP_VARS = ("LD_LIBRARY_PATH", "_ROS_WHEELS_BOOTSTRAP_COMPLETE")

#: The Fast DDS profile of the loopback transport.
LOOPBACK_PROFILE = CONFIG_DIR / "fastdds" / "loopback.xml"

#: The variables Fast DDS reads its default profile file from (2.x, and 3.x).
PROFILE_VARS = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")

RANGE_VAR = "ROS_AUTOMATIC_DISCOVERY_RANGE"

#: The DDS-RTPS port mapping: domain ``d`` owns the UDP ports ``PORT_BASE + DOMAIN_GAIN * d``
#: up to 249 above (multicast discovery and user ports at offsets 0 and 1, each participant's
#: unicast ports at 10 + 2 i and 11 + 2 i).
PORT_BASE = 7400
DOMAIN_GAIN = 250

#: Offset of the port a starting run binds to hold its domain: offsets 2-9 are never used by a
#: participant, and a socket bound there shows the domain as taken to the next probe.
RESERVATION_OFFSET = 2

#: The node parameter file every node of a run declares for the run token, and the parameter.
RUN_PARAMETERS = "run"
RUN_TOKEN_PARAMETER = "run_token"


# --- transport -----------------------------------------------------------------------------


def transport_env(*, network: bool = False) -> dict[str, str]:
    """The transport and discovery variables of a run: loopback only, or the local network."""
    if network:
        return {RANGE_VAR: "SUBNET"}
    profile = str(LOOPBACK_PROFILE)
    return {RANGE_VAR: "SYSTEM_DEFAULT", **{var: profile for var in PROFILE_VARS}}


def apply_defaults(env: dict[str, str] | None = None, *, log_dir: str | Path | None = None) -> dict:
    """Fill in the project's defaults (in ``os.environ`` unless ``env`` is given); returns it.

    Transport: when neither the discovery range nor a Fast DDS profile is set, the loopback
    profile; when only a profile file is set, LOCALHOST discovery with it.
    """
    target = os.environ if env is None else env
    if RANGE_VAR not in target and not any(var in target for var in PROFILE_VARS):
        target.update(transport_env())
    target.setdefault(RANGE_VAR, "LOCALHOST")
    if "ROS_LOG_DIR" not in target:
        folder = Path(log_dir) if log_dir else Path(tempfile.gettempdir()) / "lander_ros_log"
        folder.mkdir(parents=True, exist_ok=True)
        target["ROS_LOG_DIR"] = str(folder)
    return target


def child_env(
    *,
    domain_id: int,
    log_dir: str | Path,
    base: Mapping[str, str] | None = None,
    extra: Mapping[str, str] | None = None,
    network: bool = False,
) -> dict[str, str]:
    """The environment of a process the project starts for a run on ``domain_id``.

    The run's transport (:func:`transport_env`) replaces whatever ``base`` says about it: loopback
    only unless ``network``; with ``network`` a Fast DDS profile file of ``base`` is kept.
    """
    env = {
        k: v for k, v in (os.environ if base is None else base).items() if k not in _BOOTSTRAP_VARS
    }
    if not network:
        for var in PROFILE_VARS:
            env.pop(var, None)
    env.update(transport_env(network=network))
    env["ROS_DOMAIN_ID"] = str(domain_id)
    Path(log_dir).mkdir(parents=True, exist_ok=True)
    env["ROS_LOG_DIR"] = str(log_dir)
    env.setdefault("PYTHONUNBUFFERED", "1")
    if extra:
        env.update(extra)
    return env


# --- a free domain -------------------------------------------------------------------------


def domain_of_port(port: int) -> int | None:
    """The ROS domain an RTPS port belongs to (None below the port base)."""
    return None if port < PORT_BASE else (port - PORT_BASE) // DOMAIN_GAIN


def bound_udp_ports(proc_net: Path = Path("/proc/net")) -> set[int] | None:
    """Local ports of every UDP socket of this machine's network namespace, any process of any
    user (``/proc/net/udp`` and ``udp6``); None where that table cannot be read."""
    ports: set[int] = set()
    found = False
    for name in ("udp", "udp6"):
        try:
            lines = (proc_net / name).read_text().splitlines()[1:]
        except OSError:
            continue
        found = True
        for line in lines:
            fields = line.split()
            if len(fields) > 1 and ":" in fields[1]:
                ports.add(int(fields[1].rsplit(":", 1)[1], 16))
    return ports if found else None


def domains_in_use(ports: Iterable[int] | None = None) -> set[int]:
    """Domains with a participant (or a run's reservation) on this machine: those owning a bound
    UDP port. Empty when the socket table cannot be read (then nothing is known)."""
    ports = bound_udp_ports() if ports is None else ports
    return {d for d in (domain_of_port(p) for p in ports or ()) if d is not None}


def _candidates(seed: int | None) -> list[int]:
    """Domains in the order they are tried: from the seed's one upward, or shuffled."""
    domains = list(DOMAIN_RANGE)
    if seed is None:
        random.SystemRandom().shuffle(domains)
        return domains
    start = seed % len(domains)
    return domains[start:] + domains[:start]


def pick_domain_id(seed: int | None = None, *, exclude: Iterable[int] = ()) -> int:
    """A domain ID no participant on this machine uses (the seed's, else the next free one;
    without a seed a random free one). When every domain is taken, the first candidate.

    How reliable: every DDS participant binds its discovery ports in its domain's block for as
    long as it lives, so a live participant of this machine's network namespace (of any user,
    any ROS distribution or vendor using the standard port mapping) is always seen and a dead one
    never. Not seen: participants on other machines (reachable only with ``network``), in other
    network namespaces (a container with a network of its own), or that start after the probe;
    :func:`reserve_domain` closes that gap between two runs of this project.
    """
    taken = domains_in_use() | set(exclude)
    candidates = _candidates(seed)
    for domain in candidates:
        if domain not in taken:
            return domain
    return candidates[0]


class DomainReservation:
    """A free domain held by a bound UDP socket on one of its unused ports (see
    :data:`RESERVATION_OFFSET`) until :meth:`close`, so that no other run picks it meanwhile."""

    def __init__(self, domain_id: int, sock: socket.socket | None) -> None:
        self.domain_id = domain_id
        self._socket = sock

    def close(self) -> None:
        if self._socket is not None:
            self._socket.close()
            self._socket = None

    def __enter__(self) -> DomainReservation:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def reservation_port(domain_id: int) -> int:
    return PORT_BASE + DOMAIN_GAIN * domain_id + RESERVATION_OFFSET


def reserve_domain(seed: int | None = None) -> DomainReservation:
    """Pick a free domain (:func:`pick_domain_id`) and hold it. Binding the reservation port is
    atomic, so of two runs probing at once only one gets a domain; the other takes the next.
    When no free domain can be held, the first candidate is returned unheld."""
    tried: set[int] = set()
    while len(tried) < len(DOMAIN_RANGE):
        domain = pick_domain_id(seed, exclude=tried)
        if domain in tried:
            break
        tried.add(domain)
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sock.bind(("127.0.0.1", reservation_port(domain)))
        except OSError:
            sock.close()
            continue
        return DomainReservation(domain, sock)
    return DomainReservation(pick_domain_id(seed), None)


# --- the run token -------------------------------------------------------------------------


def new_run_token() -> str:
    """A fresh random token for one run."""
    return secrets.token_hex(16)


def token_refusal(expected: str, given: str) -> str:
    """Why a request must be refused ("" when it may be served): a node with a token
    (``expected``) serves only requests that carry the same; a node without one serves all."""
    if not expected:
        return ""
    if hmac.compare_digest(expected.encode(), str(given).encode()):
        return ""
    if not given:
        return "run_token: missing (this node serves its own run only)"
    return "run_token: not this run's token (this node serves its own run only)"
