"""Reading a lander recording (MCAP) back into per-episode numpy series.

Messages are decoded with ``mcap-ros2-support`` from the schemas embedded in the file and turned
into the project's dataclasses by the functions the nodes use (:mod:`lander_msgs_py.decode`), so
reading needs neither ``rclpy`` nor the interface package. A file that was never finished (its
recorder was killed) has no summary: it is then read as a stream, and the records up to the
first incomplete one (at most the chunk being written when the process died) are used.

Messages are decoded one by one: a message that cannot be decoded (a truncated or corrupt CDR
payload, which a participant can publish on any topic and the recorder stores as it came) or
whose fields cannot be used (an unknown phase, thrust arrays of the wrong length) is left out and
counted per topic (:attr:`Recording.bad_messages`); the rest is analysed. A channel whose schema
cannot be decoded counts all its messages so.

Episodes: every state, command, applied-thrust and status message carries its episode number.
The guidance path of an episode is the latest path received (by log time) before that episode's
release, i.e. its first state in phase FLYING or later. When none was received before release
(the recorder matched the latched path only after the flight had begun) the first path received
after the release, and before the next episode's, is used, and the episode says so.
"""

from __future__ import annotations

import io
import struct
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from mcap.exceptions import McapError
from mcap.reader import NonSeekingReader, SeekingReader
from mcap.records import Channel, Schema
from mcap_ros2.decoder import DecoderFactory

from lander_core import types
from lander_msgs_py import decode, topics

MCAP_MAGIC = b"\x89MCAP0\r\n"

ANALYSED_TOPICS = topics.names(topics.LANDER_TOPICS)


class RecordingError(ValueError):
    """The file is missing, is not an MCAP file, or cannot be decoded."""


# --- raw access --------------------------------------------------------------------------------


@dataclass(frozen=True)
class RawMessage:
    topic: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes
    channel_id: int


@dataclass(frozen=True)
class ChannelInfo:
    topic: str
    type_name: str
    message_encoding: str
    metadata: dict[str, str]
    schema: Schema | None


@dataclass
class RawRecording:
    """Every message of a file (sorted by log time) and its channels."""

    path: Path
    channels: dict[int, ChannelInfo]
    messages: list[RawMessage]
    complete: bool  # the file was finished (it has a summary)

    def channel_of(self, topic: str) -> ChannelInfo | None:
        for info in self.channels.values():
            if info.topic == topic:
                return info
        return None

    @property
    def message_counts(self) -> dict[str, int]:
        counts = Counter(self.channels[m.channel_id].topic for m in self.messages)
        return dict(counts)


def _check_file(path: Path) -> None:
    if not path.exists():
        raise RecordingError(f"{path}: no such file")
    if not path.is_file():
        raise RecordingError(f"{path}: not a file")
    with open(path, "rb") as f:
        magic = f.read(len(MCAP_MAGIC))
    if magic != MCAP_MAGIC:
        raise RecordingError(f"{path}: not an MCAP file (bad magic bytes)")


def _keep(schema, channel, message, wanted, channels: dict, messages: list) -> None:
    """Append one message of a wanted topic, and its channel, to what is being read."""
    if wanted is not None and channel.topic not in wanted:
        return
    channels.setdefault(channel.id, _channel_info(channel, schema))
    messages.append(
        RawMessage(
            channel.topic, message.log_time, message.publish_time, bytes(message.data), channel.id
        )
    )


def _channel_info(channel: Channel, schema: Schema | None) -> ChannelInfo:
    return ChannelInfo(
        channel.topic,
        schema.name if schema else "",
        channel.message_encoding,
        dict(channel.metadata),
        schema,
    )


def read_raw(path: str | Path, topics: tuple[str, ...] | None = None) -> RawRecording:
    """All messages of ``topics`` (default: all) in log-time order; see the module docstring."""
    path = Path(path)
    _check_file(path)
    wanted = None if topics is None else set(topics)
    channels: dict[int, ChannelInfo] = {}
    messages: list[RawMessage] = []
    with open(path, "rb") as f:
        summary = None
        try:
            summary = SeekingReader(f).get_summary()
        except (McapError, struct.error, EOFError, ValueError, OSError):
            summary = None
        if summary is not None and summary.statistics is not None:
            f.seek(0)
            reader = SeekingReader(f)
            for schema, channel, message in reader.iter_messages(log_time_order=True):
                _keep(schema, channel, message, wanted, channels, messages)
            for channel in summary.channels.values():
                if wanted is None or channel.topic in wanted:
                    schema = summary.schemas.get(channel.schema_id)
                    channels.setdefault(channel.id, _channel_info(channel, schema))
            return RawRecording(path, channels, messages, complete=True)
        f.seek(0)
        reader = NonSeekingReader(io.BufferedReader(f))
        try:
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                _keep(schema, channel, message, wanted, channels, messages)
        except (McapError, struct.error, EOFError, ValueError) as exc:
            if not messages and not channels:
                raise RecordingError(f"{path}: unreadable MCAP file: {exc}") from exc
            # an unfinished file: everything up to the incomplete record is kept
    messages.sort(key=lambda m: m.log_time_ns)
    return RawRecording(path, channels, messages, complete=False)


def decode_all(
    raw: RawRecording, topics: tuple[str, ...] | None = None, *, bad: Counter | None = None
) -> dict[str, list]:
    """Decoded messages per topic, as ``(log_time_ns, message)`` pairs in log-time order.

    A message that cannot be decoded is left out and counted in ``bad`` (per topic); without
    ``bad``, it raises :class:`RecordingError`.
    """
    factory = DecoderFactory()
    decoders: dict[int, object] = {}
    out: dict[str, list] = {}
    for m in raw.messages:
        if topics is not None and m.topic not in topics:
            continue
        if m.channel_id not in decoders:
            decoders[m.channel_id] = _decoder(factory, raw, m.channel_id, strict=bad is None)
        decoder = decoders[m.channel_id]
        try:
            if decoder is None:
                raise ValueError("no decoder for its channel")
            message = decoder(m.data)
        except Exception as exc:  # noqa: BLE001 - any malformed payload: struct, unicode, ...
            if bad is None:
                raise RecordingError(
                    f"{raw.path}: a message on {m.topic} cannot be decoded: "
                    f"{type(exc).__name__}: {exc}"
                ) from exc
            bad[m.topic] += 1
            continue
        out.setdefault(m.topic, []).append((m.log_time_ns, message))
    return out


def _decoder(factory: DecoderFactory, raw: RawRecording, channel_id: int, *, strict: bool):
    """The decoder of a channel; None (its messages count as bad) unless ``strict``."""
    info = raw.channels[channel_id]
    try:
        decoder = factory.decoder_for(info.message_encoding, info.schema)
        problem = "" if decoder is not None else "it is not a cdr/ros2msg channel"
    except Exception as exc:  # noqa: BLE001 - a schema the decoder cannot parse
        decoder, problem = None, f"its schema cannot be read: {exc}"
    if decoder is None and strict:
        raise RecordingError(f"{raw.path}: cannot decode {info.topic}: {problem}")
    return decoder


# --- per-episode series ------------------------------------------------------------------------


@dataclass
class StateSeries:
    t_s: np.ndarray
    tick: np.ndarray
    pos_world_m: np.ndarray  # (N, 3)
    vel_world_m_s: np.ndarray  # (N, 3)
    q_world_body: np.ndarray  # (N, 4) x, y, z, w
    omega_world_rad_s: np.ndarray  # (N, 3)
    mass_kg: np.ndarray
    propellant_kg: np.ndarray
    foot_contact: np.ndarray  # (N, 4) bool
    phase: np.ndarray  # (N,) FlightPhase values
    log_time_ns: np.ndarray

    def __len__(self) -> int:
        return int(self.t_s.shape[0])

    @classmethod
    def from_messages(cls, items: list) -> StateSeries:
        states = [decode.msg_to_state(m) for _, m in items]

        def rows(name: str, width: int) -> np.ndarray:
            return np.array([getattr(s, name) for s in states], dtype=float).reshape(-1, width)

        return cls(
            t_s=np.array([s.t_s for s in states], dtype=float),
            tick=np.array([s.tick for s in states], dtype=np.int64),
            pos_world_m=rows("pos_world_m", 3),
            vel_world_m_s=rows("vel_world_m_s", 3),
            q_world_body=rows("q_world_body", 4),
            omega_world_rad_s=rows("omega_world_rad_s", 3),
            mass_kg=np.array([s.mass_kg for s in states], dtype=float),
            propellant_kg=np.array([m.propellant_kg for _, m in items], dtype=float),
            foot_contact=np.array([s.foot_contacts for s in states], dtype=bool).reshape(-1, 4),
            phase=np.array([int(s.phase) for s in states], dtype=np.int64),
            log_time_ns=np.array([t for t, _ in items], dtype=np.int64),
        )


@dataclass
class CommandSeries:
    tick: np.ndarray
    state_tick: np.ndarray
    upper_n: np.ndarray  # (N, 4)
    lower_n: np.ndarray  # (N, 4)
    residual_q_n: np.ndarray
    t_ref_s: np.ndarray
    thrust_off: np.ndarray
    t_s: np.ndarray  # header stamp
    log_time_ns: np.ndarray
    #: GuidancePath.path_id of the path each command followed (0: none, or recorded before
    #: commands named it)
    path_id: np.ndarray | None = None
    attitude_ref: np.ndarray | None = None  # (N, 4) q_ref of each command (None: upright)

    def __post_init__(self) -> None:
        if self.path_id is None:
            self.path_id = np.zeros(self.tick.shape, dtype=np.int64)

    def __len__(self) -> int:
        return int(self.tick.shape[0])

    @classmethod
    def from_messages(cls, items: list) -> CommandSeries:
        cmds = [decode.msg_to_command(m) for _, m in items]
        return cls(
            tick=np.array([c.tick for c in cmds], dtype=np.int64),
            state_tick=np.array([c.state_tick for c in cmds], dtype=np.int64),
            upper_n=np.array([c.upper_n for c in cmds], dtype=float).reshape(-1, 4),
            lower_n=np.array([c.lower_n for c in cmds], dtype=float).reshape(-1, 4),
            residual_q_n=np.array([c.residual_q_n for c in cmds], dtype=float),
            t_ref_s=np.array([c.t_ref_s for c in cmds], dtype=float),
            thrust_off=np.array([m.thrust_off for _, m in items], dtype=bool),
            t_s=np.array([c.t_s for c in cmds], dtype=float),
            log_time_ns=np.array([t for t, _ in items], dtype=np.int64),
            attitude_ref=np.array([c.attitude_ref for c in cmds], dtype=float).reshape(-1, 4),
            path_id=np.array([int(getattr(m, "path_id", 0)) for _, m in items], dtype=np.int64),
        )


@dataclass
class AppliedSeries:
    tick: np.ndarray
    command_tick: np.ndarray
    stale: np.ndarray
    upper_n: np.ndarray  # (N, 4)
    lower_n: np.ndarray  # (N, 4)
    mass_flow_kg_s: np.ndarray
    t_s: np.ndarray  # header stamp: simulation time
    log_time_ns: np.ndarray

    def __len__(self) -> int:
        return int(self.tick.shape[0])

    @classmethod
    def from_messages(cls, items: list) -> AppliedSeries:
        return cls(
            tick=np.array([m.tick for _, m in items], dtype=np.int64),
            command_tick=np.array([m.command_tick for _, m in items], dtype=np.int64),
            stale=np.array([m.stale for _, m in items], dtype=bool),
            upper_n=np.array([list(m.upper_n) for _, m in items], dtype=float).reshape(-1, 4),
            lower_n=np.array([list(m.lower_n) for _, m in items], dtype=float).reshape(-1, 4),
            mass_flow_kg_s=np.array([m.mass_flow_kg_s for _, m in items], dtype=float),
            t_s=np.array([decode.time_s(m.header.stamp) for _, m in items], dtype=float),
            log_time_ns=np.array([t for t, _ in items], dtype=np.int64),
        )


@dataclass
class TimingSeries:
    """The controller's timing reports (``ControlTiming``); empty in recordings made before the
    controller published them."""

    event: np.ndarray  # ControlTiming.EVENT_* values
    mode: list[str]
    state_tick: np.ndarray
    command_tick: np.ndarray
    period_s: np.ndarray
    due_s: np.ndarray  # TIMER: when the tick was due (controller's clock)
    lateness_s: np.ndarray
    skipped: np.ndarray
    t_s: np.ndarray  # header stamp: the controller's clock
    log_time_ns: np.ndarray
    replans: np.ndarray | None = None  # re-plans that took over so far in the episode
    replans_failed: np.ndarray | None = None  # re-plans failed, late or refused so far

    def __len__(self) -> int:
        return int(self.event.shape[0])

    @classmethod
    def from_messages(cls, items: list) -> TimingSeries:
        return cls(
            event=np.array([m.event for _, m in items], dtype=np.int64),
            mode=[str(m.mode) for _, m in items],
            state_tick=np.array([m.state_tick for _, m in items], dtype=np.int64),
            command_tick=np.array([m.command_tick for _, m in items], dtype=np.int64),
            period_s=np.array([m.period_s for _, m in items], dtype=float),
            due_s=np.array([decode.time_s(m.due) for _, m in items], dtype=float),
            lateness_s=np.array([m.lateness_s for _, m in items], dtype=float),
            skipped=np.array([m.skipped for _, m in items], dtype=np.int64),
            t_s=np.array([decode.time_s(m.header.stamp) for _, m in items], dtype=float),
            log_time_ns=np.array([t for t, _ in items], dtype=np.int64),
            replans=np.array([int(getattr(m, "replans", 0)) for _, m in items], dtype=np.int64),
            replans_failed=np.array(
                [int(getattr(m, "replans_failed", 0)) for _, m in items], dtype=np.int64
            ),
        )


@dataclass(frozen=True)
class ServedPath:
    """A path the guidance served (a release plan or a re-plan), as recorded."""

    path_id: int  # 0: recorded before paths were numbered
    episode: int  # the requesting client's episode (0: not given)
    start_s: float  # episode time of the path's t_s[0]
    replan: bool
    cpu_time_s: float  # CPU time of the guidance process on it (0: not recorded)
    path: types.GuidancePath
    log_time_ns: int = 0


@dataclass(frozen=True)
class StatusRecord:
    episode: int
    phase: types.FlightPhase
    outcome: types.Outcome
    reason: str
    t_s: float
    tick: int
    touchdown_speed_m_s: float
    miss_distance_m: float
    miss_horizontal_m: float
    fuel_used_kg: float
    stale_commands: int
    rejected_commands: int
    oversize_commands: int = 0  # absent (0) in recordings made before it was counted
    #: fast mode: clock advances forced by the wall-clock deadline (None: recorded before the
    #: simulator counted them)
    clock_deadline_misses: int | None = None
    #: the guidance status of the release command (GuidanceStatus value; None: not recorded, or
    #: no command released the vehicle) and the guidance's message
    guidance_status: int | None = None
    guidance_message: str = ""
    faults: str = ""  # the simulator's injected faults (lander_core.faults spelling)
    dropped_commands: int = 0
    frozen_states: int = 0

    @classmethod
    def from_message(cls, m) -> StatusRecord:
        return cls(
            episode=int(m.episode),
            phase=types.FlightPhase(m.phase),
            outcome=types.Outcome(m.outcome),
            reason=str(m.reason),
            t_s=float(m.t_s),
            tick=int(m.tick),
            touchdown_speed_m_s=float(m.touchdown_speed_m_s),
            miss_distance_m=float(m.miss_distance_m),
            miss_horizontal_m=float(m.miss_horizontal_m),
            fuel_used_kg=float(m.fuel_used_kg),
            stale_commands=int(m.stale_commands),
            rejected_commands=int(m.rejected_commands),
            oversize_commands=int(getattr(m, "oversize_commands", 0)),
            clock_deadline_misses=(
                int(m.clock_deadline_misses) if hasattr(m, "clock_deadline_misses") else None
            ),
            guidance_status=_known_guidance(getattr(m, "guidance_status", None)),
            guidance_message=str(getattr(m, "guidance_message", "")),
            faults=str(getattr(m, "faults", "")),
            dropped_commands=int(getattr(m, "dropped_commands", 0)),
            frozen_states=int(getattr(m, "frozen_states", 0)),
        )


def _known_guidance(value) -> int | None:
    """A recorded guidance status, None when it names none (not recorded, or unknown)."""
    if value is None:
        return None
    try:
        return int(types.GuidanceStatus(int(value)))
    except ValueError:
        return None


@dataclass
class EpisodeData:
    episode: int
    states: StateSeries
    commands: CommandSeries
    applied: AppliedSeries
    path: types.GuidancePath | None
    status: StatusRecord | None  # the last status of the episode
    release_log_time_ns: int | None  # log time of the first state in flight
    path_after_release: bool = False  # the path was received only after the release
    timing: TimingSeries = field(default_factory=lambda: TimingSeries.from_messages([]))
    #: the paths served for this episode that commands followed, by path id (the release plan
    #: and the re-plans that took over; empty when commands name no path)
    paths_in_force: dict[int, ServedPath] = field(default_factory=dict)
    #: re-plans that took over and that failed or came late (None: not recorded)
    replans: int | None = None
    replans_failed: int | None = None
    #: CPU time of the guidance process on each re-plan served for this episode, s
    replan_cpu_s: list[float] = field(default_factory=list)


@dataclass
class Recording:
    path: Path
    episodes: dict[int, EpisodeData]
    complete: bool
    message_counts: dict[str, int]
    paths: list[tuple[int, types.GuidancePath]] = field(default_factory=list)
    #: messages left out per topic: not decodable, or fields that cannot be used
    bad_messages: dict[str, int] = field(default_factory=dict)
    #: episodes left out: seen only through the latched status of an episode that ended before
    #: the recording began (a campaign's graph records each job into its own file)
    earlier_episodes: list[int] = field(default_factory=list)

    @property
    def bad_message_count(self) -> int:
        return sum(self.bad_messages.values())


def _usable(topic: str, msg) -> bool:
    """Whether a decoded message's fields can be used by the series of its topic."""
    try:
        if topic == topics.STATE.name:
            decode.msg_to_state(msg)
            return len(msg.foot_contact) == 4
        if topic in (topics.COMMAND.name, topics.APPLIED.name):
            return len(msg.upper_n) == 4 and len(msg.lower_n) == 4
        if topic == topics.STATUS.name:
            StatusRecord.from_message(msg)
        return True
    except Exception:  # noqa: BLE001 - any field that does not convert
        return False


def _by_episode(items: list) -> dict[int, list]:
    out: dict[int, list] = {}
    for item in items:
        out.setdefault(int(item[1].episode), []).append(item)
    return out


def read_recording(path: str | Path) -> Recording:
    """The per-episode series of a recording; raises :class:`RecordingError` for a file that is
    missing or not MCAP. Bad messages are left out and counted (see the module docstring)."""
    raw = read_raw(path, ANALYSED_TOPICS)
    bad: Counter = Counter()
    decoded = decode_all(raw, bad=bad)
    for topic, items in decoded.items():
        kept = [item for item in items if _usable(topic, item[1])]
        bad[topic] += len(items) - len(kept)
        decoded[topic] = kept
    paths: list[tuple[int, types.GuidancePath]] = []
    served: list[ServedPath] = []
    for log_ns, m in decoded.get(topics.PATH.name, []):
        try:
            planned = decode.msg_to_path(m)
        except Exception:  # noqa: BLE001 - a malformed path is no reference
            bad[topics.PATH.name] += 1  # its episode reports no path
            continue
        item = ServedPath(
            path_id=int(getattr(m, "path_id", 0)),
            episode=int(getattr(m, "episode", 0)),
            start_s=float(getattr(m, "start_time_s", 0.0)),
            replan=bool(getattr(m, "replan", False)),
            cpu_time_s=float(getattr(m, "cpu_time_s", 0.0)),
            path=planned,
            log_time_ns=log_ns,
        )
        served.append(item)
        if not item.replan:  # a re-plan is never an episode's first plan
            paths.append((log_ns, planned))
    by_id = {p.path_id: p for p in served if p.path_id > 0}
    states = _by_episode(decoded.get(topics.STATE.name, []))
    commands = _by_episode(decoded.get(topics.COMMAND.name, []))
    applied = _by_episode(decoded.get(topics.APPLIED.name, []))
    statuses = _by_episode(decoded.get(topics.STATUS.name, []))
    timing = _by_episode(decoded.get(topics.TIMING.name, []))
    episodes: dict[int, EpisodeData] = {}
    numbers = [
        n for n in sorted(set(states) | set(commands) | set(applied) | set(statuses)) if n != 0
    ]  # 0: no episode running
    # A recorder that joins a graph gets the latched status of the episode flown before it
    # began: an episode of statuses only, below the first one with data, is not in the file.
    flown = [n for n in numbers if n in states or n in commands or n in applied]
    earlier = [n for n in numbers if flown and n < flown[0] and n not in flown]
    numbers = [n for n in numbers if n not in earlier]
    series_of = {n: StateSeries.from_messages(states.get(n, [])) for n in numbers}
    releases = {}
    for number in numbers:
        flying = np.flatnonzero(series_of[number].phase >= int(types.FlightPhase.FLYING))
        releases[number] = int(series_of[number].log_time_ns[flying[0]]) if flying.size else None
    for number in numbers:
        series, release_ns = series_of[number], releases[number]
        chosen, late = None, False
        if release_ns is not None:
            before = [p for t, p in paths if t <= release_ns]
            later = [r for r in releases.values() if r is not None and r > release_ns]
            next_release = min(later) if later else None
            after = [
                p
                for t, p in paths
                if t > release_ns and (next_release is None or t <= next_release)
            ]
            if before:
                chosen = before[-1]
            elif after:
                chosen, late = after[0], True
        status_items = statuses.get(number, [])
        cmds = CommandSeries.from_messages(commands.get(number, []))
        tm = TimingSeries.from_messages(timing.get(number, []))
        in_force = {int(i): by_id[int(i)] for i in np.unique(cmds.path_id) if int(i) in by_id}
        episodes[number] = EpisodeData(
            episode=number,
            states=series,
            commands=cmds,
            applied=AppliedSeries.from_messages(applied.get(number, [])),
            path=chosen,
            status=StatusRecord.from_message(status_items[-1][1]) if status_items else None,
            release_log_time_ns=release_ns,
            path_after_release=late,
            timing=tm,
            paths_in_force=in_force,
            replans=int(tm.replans[-1]) if len(tm) and tm.replans is not None else None,
            replans_failed=(
                int(tm.replans_failed[-1]) if len(tm) and tm.replans_failed is not None else None
            ),
            replan_cpu_s=[p.cpu_time_s for p in served if p.replan and p.episode == number],
        )
    return Recording(
        Path(path),
        episodes,
        raw.complete,
        raw.message_counts,
        paths,
        bad_messages={topic: n for topic, n in sorted(bad.items()) if n},
        earlier_episodes=earlier,
    )
