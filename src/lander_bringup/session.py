"""One run of the graph: start the children, connect, fly the episodes, stop everything.

What a stopped child means for the run (:data:`NODE_ROLES`): the controller and the simulator
are needed in flight, so the episode ends at once (the simulator ends it ABORTED, or NOT_FLOWN
before release, naming the node; without a simulator the bringup writes the verdict); the
guidance is needed until release (a plan), the recorder for the record, so the episode they
stopped in flies to its end; after any of these four no episode is flown any more. The bridge
and the Foxglove server are only watched: the run goes on without them. Every lost node is named
in the summary and makes the run exit 1.

Faults ``kill:NODE@TIME`` are carried out here: the child is SIGKILLed once the first episode's
latest state has reached TIME since release (the state the kill was decided on is reported: in
lockstep and fast mode the simulation runs on while the signal travels).

SIGINT and SIGTERM end the run the same way (:class:`RunInterrupted`): the running episode is
ended ABORTED ("interrupted by SIGINT"), every child is stopped, and the caller says so. rclpy's
own signal handlers are not installed (they would end the spin with ExternalShutdownException
at a moment of their choosing).
"""

from __future__ import annotations

import os
import signal
import time
from dataclasses import dataclass, field
from pathlib import Path

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.signals import SignalHandlerOptions

from lander_bringup import shm
from lander_bringup.orchestrator import EpisodeEnd, Orchestrator, SetupError
from lander_bringup.processes import Child, ProcessGroup
from lander_core.faults import Fault
from lander_core.types import FlightPhase
from lander_msgs_py.executors import BRINGUP_GATHER_S, GatheringExecutor

#: Stop order: the controller first, the recorder last so it keeps everything up to the end.
STOP_ORDER = ["control", "sim", "guidance", "recorder"]
#: Wall time allowed on top of an episode's simulated timeout (planning, start-up).
EPISODE_SLACK_S = 60.0
#: Longest wall time from the reset to the release of the vehicle (the plan included), s.
RELEASE_TIMEOUT_S = 120.0
#: How often the shared memory of the children is noted while they run, s (wall).
SHM_NOTE_PERIOD_S = 1.0
#: Longest wall wait for the simulator to end the running episode after a signal, s.
INTERRUPT_ABORT_S = 3.0
#: The episode a kill fault acts in.
KILL_EPISODE = 1


@dataclass(frozen=True)
class NodeRole:
    """What a child's loss means: its name in words, whether the episode ends at once (in
    flight; before release for ``needed_to_release``), whether the run stops after it."""

    title: str
    needed_in_flight: bool
    needed_to_release: bool
    stops_run: bool


NODE_ROLES = {
    "control": NodeRole("controller", True, True, True),
    "sim": NodeRole("simulator", True, True, True),
    "guidance": NodeRole("guidance", False, True, True),
    "recorder": NodeRole("recorder", False, False, True),
    "viz": NodeRole("bridge", False, False, False),
    "foxglove": NodeRole("Foxglove server", False, False, False),
}
#: A child of no known role (stopped): as the bridge.
OTHER_ROLE = NodeRole("node", False, False, False)


def role_of(name: str) -> NodeRole:
    return NODE_ROLES.get(name, OTHER_ROLE)


class RunInterrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM during the run (``signame`` says which)."""

    def __init__(self, signame: str = "SIGINT") -> None:
        super().__init__(signame)
        self.signame = signame


@dataclass
class LostNode:
    """A child that stopped before the run stopped it."""

    node: str
    cause: str  # "killed by SIGKILL", "exited with code 1"
    fault: str  # the fault that killed it ("": it died by itself)
    episode: int  # the episode running (or last run) when it was found stopped; 0: none yet
    t_s: float | None  # time of the episode's latest state then (None: no state)
    phase: str  # the phase of that state

    @property
    def title(self) -> str:
        return role_of(self.node).title

    def reason(self) -> str:
        """The episode's reason when this loss ended it."""
        by = f", on purpose (--fault {self.fault})" if self.fault else ""
        at = f" at t = {self.t_s:.2f} s" if self.t_s is not None else ""
        return f"{self.title} stopped: {self.node} {self.cause}{by}{at}"

    def to_dict(self) -> dict:
        return {
            "node": self.node,
            "role": self.title,
            "cause": self.cause,
            "fault": self.fault or None,
            "episode": self.episode,
            "t_s": self.t_s,
            "phase": self.phase,
        }


@dataclass
class KillRecord:
    """A kill fault and what became of it."""

    fault: Fault
    done: bool = False
    episode: int = 0
    t_s: float | None = None  # the time of the state the kill was decided on
    note: str = ""  # why it was not carried out

    def to_dict(self) -> dict:
        return {
            "fault": self.fault.spec,
            "done": self.done,
            "episode": self.episode or None,
            "t_s": self.t_s,
            "note": self.note,
        }


@dataclass
class RunOutcome:
    """What :func:`run_session` returns: the episodes' ends and what happened to the run."""

    ends: list[EpisodeEnd]
    wall_time_s: float
    lost: list[LostNode] = field(default_factory=list)
    kills: list[KillRecord] = field(default_factory=list)
    stopped_early: str = ""  # why the remaining episodes were not flown ("": all were)
    shm_removed: list[str] = field(default_factory=list)
    shm_kept: dict[str, set[int]] = field(default_factory=dict)
    interrupted: str = ""  # the signal that ended the run ("": none)

    def lost_node(self, name: str) -> LostNode | None:
        return next((n for n in self.lost if n.node == name), None)


class RunWatch:
    """Called on every turn of an episode: carries out the kill faults that are due, finds the
    children that stopped, and says when the episode must end at once."""

    def __init__(self, group: ProcessGroup, kills: list[Fault]) -> None:
        self._group = group
        self.kills = [KillRecord(f) for f in kills]
        self.lost: list[LostNode] = []
        self._next_note = 0.0

    def stops_run(self) -> LostNode | None:
        """The first lost node after which no episode is flown (None: the run goes on)."""
        return next((n for n in self.lost if role_of(n.node).stops_run), None)

    def check(self, episode: int, state) -> tuple[str, bool] | None:
        """(reason, simulator alive) when the episode must end now; None to go on."""
        now = time.monotonic()
        if now >= self._next_note:
            self._group.note_shm()
            self._next_note = now + SHM_NOTE_PERIOD_S
        if state is not None and episode == KILL_EPISODE:
            self._kill_due(episode, state)
        self.find_lost(episode, state)
        released = state is not None and state.phase not in (FlightPhase.IDLE, FlightPhase.WAITING)
        ending = [
            n
            for n in self.lost
            if n.episode == episode
            and (
                role_of(n.node).needed_in_flight
                or (role_of(n.node).needed_to_release and not released)
            )
        ]
        if not ending:
            return None
        sim = self._group.child("sim")
        return ending[0].reason(), sim is not None and sim.running

    def find_lost(self, episode: int, state) -> list[LostNode]:
        """Note the children that stopped since the last look."""
        found = []
        for child in self._group.newly_lost():
            found.append(self._lost(child, episode, state))
        self.lost += found
        return found

    def after_episode(self, end: EpisodeEnd) -> None:
        """The episode ended: kills that never became due are reported as not carried out."""
        for k in self.kills:
            if not k.done and not k.note and end.episode == KILL_EPISODE:
                k.note = (
                    f"episode {end.episode} ended ({end.outcome.label}) at t = {end.t_s:.2f} s, "
                    f"before {k.fault.at_s:g} s"
                )

    def _kill_due(self, episode: int, state) -> None:
        flying = state.phase in (FlightPhase.FLYING, FlightPhase.TOUCHDOWN)
        for k in self.kills:
            if k.done or k.note or not flying or not k.fault.started(state.t_s):
                continue
            child = self._group.kill(k.fault.node, k.fault.spec)
            k.done, k.episode, k.t_s = True, episode, float(state.t_s)
            if child is None:
                k.done = False
                k.note = f"{k.fault.node} had stopped already"

    def _lost(self, child: Child, episode: int, state) -> LostNode:
        kill = next((k for k in self.kills if k.done and k.fault.node == child.name), None)
        t_s = kill.t_s if kill is not None else (float(state.t_s) if state is not None else None)
        phase = FlightPhase(state.phase).name.lower() if state is not None else "none"
        return LostNode(child.name, child.exit_text, child.killed_by, episode, t_s, phase)


def _on_signal(signum, frame):
    raise RunInterrupted(signal.Signals(signum).name)


def run_session(
    args,
    *,
    scenario,
    profile: str,
    record: Path,
    env: dict,
    log_dir: Path,
    commands: dict[str, tuple],
    run_token: str = "",
    links: tuple[tuple[str, str], ...] = (),
    kills: list[Fault] | None = None,
) -> RunOutcome:
    """Fly ``args.episodes`` episodes; raises :class:`SetupError` when the graph does not come
    up and :class:`RunInterrupted` on SIGINT/SIGTERM (after stopping everything)."""
    start = time.monotonic()
    outcome = RunOutcome(ends=[], wall_time_s=0.0)
    group = ProcessGroup(env, log_dir)
    watch = RunWatch(group, list(kills or []))
    outcome.kills = watch.kills
    previous = {s: signal.signal(s, _on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = Orchestrator(progress=not args.quiet, run_token=run_token, links=links)
    executor = GatheringExecutor(gather_s=BRINGUP_GATHER_S)  # it follows the latest state
    executor.add_node(node)
    episode = 0
    try:
        for name, (module, ros_args) in commands.items():
            group.start(name, module, ros_args)
        took = node.wait_connected(
            executor, recorder=True, timeout_s=args.connect_timeout, alive=group.check_alive
        )
        print(f"run_all: graph connected in {took:.2f} s", flush=True)
        group.note_shm()
        speed = args.rate if args.mode == "fast" else 1.0
        timeout = scenario.episode.timeout_s / speed + EPISODE_SLACK_S
        if args.mode == "lockstep":
            timeout = scenario.episode.timeout_s * 5 + EPISODE_SLACK_S
        for episode in range(1, args.episodes + 1):
            stop = watch.stops_run()
            if stop is not None:
                outcome.stopped_early = (
                    f"{stop.title} stopped ({stop.node} {stop.cause}): episodes "
                    f"{episode}-{args.episodes} not flown"
                )
                print(f"run_all: {outcome.stopped_early}", flush=True)
                break
            number = episode
            end = node.run_episode(
                executor,
                episode,
                scenario="",
                timeout_s=timeout,
                release_timeout_s=RELEASE_TIMEOUT_S,
                watch=lambda state, number=number: watch.check(number, state),
            )
            outcome.ends.append(end)
            watch.find_lost(episode, node.latest_state(episode))
            watch.after_episode(end)
            print(
                f"run_all: episode {episode}: {end.outcome.label} ({end.reason}) "
                f"after {end.t_s:.2f} s simulated, {end.wall_time_s:.1f} s wall",
                flush=True,
            )
    except SetupError as exc:
        raise RuntimeError(str(exc)) from exc
    except (RunInterrupted, ExternalShutdownException) as exc:
        outcome.interrupted = getattr(exc, "signame", "SIGINT")
        for s in (signal.SIGINT, signal.SIGTERM):
            signal.signal(s, signal.SIG_IGN)  # a second signal does not cut the clean-up short
        _end_interrupted(node, executor, group, episode, outcome)
    finally:
        outcome.wall_time_s = time.monotonic() - start
        for s in (signal.SIGINT, signal.SIGTERM):
            signal.signal(s, signal.SIG_IGN)
        own = shm.held_names(os.getpid())
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
        group.stop(order=STOP_ORDER)
        watch.find_lost(episode, None)
        outcome.lost = watch.lost
        outcome.shm_removed, outcome.shm_kept = group.clean_shm(also=own)
        for s, handler in previous.items():
            signal.signal(s, handler)
    if outcome.interrupted:
        raise RunInterrupted(outcome.interrupted)
    return outcome


def _end_interrupted(node, executor, group, episode: int, outcome: RunOutcome) -> None:
    """Ask the simulator to end the running episode ABORTED, naming the signal (bounded)."""
    sim = group.child("sim")
    if not episode or sim is None or not sim.running:
        return
    state = node.latest_state(episode)
    if state is None or state.phase == FlightPhase.ENDED:
        return
    try:
        node.end_episode(
            executor,
            episode,
            f"interrupted by {outcome.interrupted}",
            time.monotonic(),
            wait_s=INTERRUPT_ABORT_S,
        )
    except Exception:  # noqa: BLE001 - the children are stopped whatever happens here
        pass
