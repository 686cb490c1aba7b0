"""Faults injected on purpose (``run_all.py --fault SPEC``): their spelling, and the pure
machinery of the ones that act inside the graph.

Spelling, one fault per ``--fault`` (several may be given)::

    kill:NODE[@TIME]            SIGKILL the child process NODE (control, guidance, sim, recorder,
                                viz, foxglove) at TIME of the first episode's flight
    drop-commands:P[@TIME]      from TIME on, the simulator drops each thrust command with
                                probability P (0 <= P <= 1), drawn reproducibly
    delay-commands:D[@TIME]     from TIME on, every thrust command is flown D later
    freeze-state:D[@TIME]       from TIME on, for D, every state the simulator publishes repeats
                                the values of the last one before TIME (its tick and time advance)

TIME and D are simulation time, a number with the unit ``s`` or ``ms`` (a bare number is
seconds); TIME counts from the release of the vehicle (default 0: the release). The three faults
of the graph act in every episode and in the simulator node (its command path and its state
publishing), each episode drawing from a generator seeded with (seed, episode), so an episode
flies the same faults whenever it is flown again in lockstep mode:

- a dropped command is never applied: the plant goes on with the command it had (its command
  timeout still applies); the command that releases the vehicle is never dropped. In lockstep
  the step a dropped command was for is flown with the previous one, so the episode goes on;
- a delay is, in lockstep and fast mode, a command age added to the one the run has
  (:class:`lander_core.latency.DelayLine`, D as a whole number of simulator ticks, rounded to the
  nearest: 50 ms is 3 ticks at 60 Hz); in realtime every command is held for D of simulation
  time after it arrived (:class:`CommandHold`), on top of the machine's own age;
- a freeze is a stuck navigation solution: the controller keeps getting states, on time, with
  the same position, velocity, attitude and mass. The recording holds what the graph saw.

This module never imports rclpy; the simulator and the bringup use it.
"""

from __future__ import annotations

import enum
import math
import re
from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Generic, TypeVar

import numpy as np

from lander_core.validate import ConfigError, shown

#: Latest TIME a fault may name, s (the longest episode timeout a scenario may set).
MAX_TIME_S = 3600.0
#: Longest delay of delay-commands, s (10 s: the latency models' largest age at 60 Hz).
MAX_DELAY_S = 10.0
#: Seed stream of the drop draws (apart from the latency model's stream of the same seed).
DROP_STREAM = 7103
#: Separator of several faults in one parameter value (the simulator's ``faults``).
SEPARATOR = ";"

C = TypeVar("C")


class FaultKind(enum.Enum):
    KILL = "kill"
    DROP_COMMANDS = "drop-commands"
    DELAY_COMMANDS = "delay-commands"
    FREEZE_STATE = "freeze-state"

    @classmethod
    def names(cls) -> tuple[str, ...]:
        return tuple(k.value for k in cls)


#: The kinds that act inside the graph (in the simulator), as opposed to a process kill.
GRAPH_KINDS = (FaultKind.DROP_COMMANDS, FaultKind.DELAY_COMMANDS, FaultKind.FREEZE_STATE)

_TIME = re.compile(r"^\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*(ms|s)?\s*$")
_NODE = re.compile(r"^[a-z][a-z0-9_]*$")


@dataclass(frozen=True)
class Fault:
    """One fault: its kind, when it starts (s from release) and its argument."""

    kind: FaultKind
    at_s: float = 0.0
    node: str = ""  # kill: the child process
    probability: float = 0.0  # drop-commands
    duration_s: float = 0.0  # delay-commands: the delay; freeze-state: how long

    @property
    def spec(self) -> str:
        """The canonical spelling, which parses back to the same fault."""
        if self.kind is FaultKind.KILL:
            value = self.node
        elif self.kind is FaultKind.DROP_COMMANDS:
            value = f"{self.probability:g}"
        else:
            value = _seconds(self.duration_s)
        at = f"@{_seconds(self.at_s)}" if self.at_s > 0.0 or self.kind is FaultKind.KILL else ""
        return f"{self.kind.value}:{value}{at}"

    def started(self, t_s: float) -> bool:
        """Whether the fault acts at ``t_s`` (s from release)."""
        return t_s >= self.at_s - 1e-9


def _seconds(value_s: float) -> str:
    if value_s != 0.0 and abs(value_s) < 1.0:
        return f"{value_s * 1e3:g}ms"
    return f"{value_s:g}s"


def parse_time(text: str, where: str, *, max_s: float = MAX_TIME_S) -> float:
    """A time (``5s``, ``500ms``, ``1.5``) in seconds, within [0, ``max_s``]."""
    match = _TIME.match(text)
    if not match:
        raise ConfigError(f"{where}: {shown(text)} is not a time (a number with s or ms)")
    value = float(match.group(1)) * (1e-3 if match.group(2) == "ms" else 1.0)
    if not (math.isfinite(value) and 0.0 <= value <= max_s):
        raise ConfigError(f"{where}: {shown(text)} must be within 0-{max_s:g} s")
    return value


def parse_fault(text: str, where: str = "--fault") -> Fault:
    """The fault a spelling names (see the module docstring); ConfigError naming ``where``."""
    spec = str(text).strip()
    kind_text, sep, rest = spec.partition(":")
    w = f"{where} {shown(spec, 80)}"
    try:
        kind = FaultKind(kind_text.strip())
    except ValueError:
        raise ConfigError(
            f"{w}: unknown fault {shown(kind_text, 40)}; expected one of "
            f"{', '.join(FaultKind.names())}"
        ) from None
    if not sep or not rest.strip():
        raise ConfigError(f"{w}: expected {kind.value}:VALUE[@TIME]")
    value, at_sep, at_text = rest.partition("@")
    at_s = parse_time(at_text, f"{w}: TIME") if at_sep else 0.0
    value = value.strip()
    if kind is FaultKind.KILL:
        if not _NODE.match(value):
            raise ConfigError(f"{w}: {shown(value, 40)} is not a node name")
        return Fault(kind, at_s, node=value)
    if kind is FaultKind.DROP_COMMANDS:
        try:
            p = float(value)
        except ValueError:
            raise ConfigError(f"{w}: probability {shown(value, 40)} is not a number") from None
        if not (math.isfinite(p) and 0.0 <= p <= 1.0):
            raise ConfigError(f"{w}: probability must be within 0-1, got {shown(value, 40)}")
        return Fault(kind, at_s, probability=p)
    limit = MAX_DELAY_S if kind is FaultKind.DELAY_COMMANDS else MAX_TIME_S
    duration = parse_time(value, f"{w}: duration", max_s=limit)
    if duration <= 0.0:
        raise ConfigError(f"{w}: the duration must be > 0")
    return Fault(kind, at_s, duration_s=duration)


def parse_faults(specs: Iterable[str], where: str = "--fault") -> tuple[Fault, ...]:
    """Every fault of ``specs``; a graph fault kind given twice, or one node killed twice, is an
    error."""
    faults = tuple(parse_fault(s, where) for s in specs)
    seen: set[tuple[FaultKind, str]] = set()
    for f in faults:
        key = (f.kind, f.node)
        if key in seen:
            what = f"kill:{f.node}" if f.kind is FaultKind.KILL else f.kind.value
            raise ConfigError(f"{where}: {what} is given twice")
        seen.add(key)
    return faults


@dataclass(frozen=True)
class GraphFaults:
    """The faults one simulator injects (its parameter ``faults``)."""

    drop: Fault | None = None
    delay: Fault | None = None
    freeze: Fault | None = None

    @property
    def any(self) -> bool:
        return any(f is not None for f in (self.drop, self.delay, self.freeze))

    @property
    def spec(self) -> str:
        """The parameter value: the canonical spellings joined by ``;`` ("" for none)."""
        return SEPARATOR.join(f.spec for f in (self.drop, self.delay, self.freeze) if f)

    @classmethod
    def of(cls, faults: Iterable[Fault]) -> GraphFaults:
        by_kind = {f.kind: f for f in faults if f.kind in GRAPH_KINDS}
        return cls(
            drop=by_kind.get(FaultKind.DROP_COMMANDS),
            delay=by_kind.get(FaultKind.DELAY_COMMANDS),
            freeze=by_kind.get(FaultKind.FREEZE_STATE),
        )

    @classmethod
    def parse(cls, text: str, where: str = "sim.faults") -> GraphFaults:
        """The faults of a parameter value ("" none); a kill is not the simulator's."""
        specs = [s for s in str(text).split(SEPARATOR) if s.strip()]
        faults = parse_faults(specs, where)
        kills = [f for f in faults if f.kind not in GRAPH_KINDS]
        if kills:
            raise ConfigError(f"{where}: {kills[0].spec} is the bringup's, not the simulator's")
        return cls.of(faults)


class CommandDrop:
    """Which commands a drop-commands fault drops: each one from its start on, independently,
    with its probability, from a generator seeded with (seed, episode)."""

    def __init__(self, fault: Fault, seed: int, episode: int) -> None:
        self._fault = fault
        self._rng = np.random.default_rng([int(seed), int(episode), DROP_STREAM])

    def drops(self, t_s: float) -> bool:
        """Whether the command received at ``t_s`` (s from release) is dropped."""
        if not self._fault.started(t_s):
            return False
        return bool(self._rng.random() < self._fault.probability)


def delay_ticks(fault: Fault, publish_hz: float) -> int:
    """The delay of a delay-commands fault in simulator ticks (nearest, at least one)."""
    return max(1, round(fault.duration_s * publish_hz))


class CommandHold(Generic[C]):
    """Realtime delay-commands: each command becomes the one to fly ``delay_s`` after it arrived
    (commands that arrived before the fault's start at once)."""

    def __init__(self, fault: Fault) -> None:
        self._fault = fault
        self._queue: deque[tuple[float, C]] = deque()

    def push(self, t_s: float, command: C) -> None:
        """A command arrived at ``t_s`` (s from release)."""
        delay = self._fault.duration_s if self._fault.started(t_s) else 0.0
        due = t_s + delay
        if self._queue and due < self._queue[-1][0]:
            due = self._queue[-1][0]  # never overtakes the one before it
        self._queue.append((due, command))

    def due(self, t_s: float) -> tuple[float, C] | None:
        """The latest command due at ``t_s`` and the time it became due (None: none became
        due since the last call); older due ones are passed over."""
        latest = None
        while self._queue and self._queue[0][0] <= t_s + 1e-9:
            latest = self._queue.popleft()
        return latest

    def __len__(self) -> int:
        return len(self._queue)


class StateFreeze:
    """The window of a freeze-state fault: [start, start + duration) of the time from release."""

    def __init__(self, fault: Fault) -> None:
        self._fault = fault

    def active(self, t_s: float) -> bool:
        f = self._fault
        return f.started(t_s) and t_s < f.at_s + f.duration_s - 1e-9
