"""The bringup's own node: waits until the graph is really connected, then drives episodes.

Connected means: the plan and reset services answer, the controller and the recorder subscribe to
the state, the simulator and the recorder subscribe to the commands. Nothing waits a fixed time.

While an episode runs, a ``watch`` callback (the session's: faults due, nodes lost) may ask to end
it; so may the wall-clock limits (not released in time, not ended in time). The episode is then
ended by the simulator, asked with the reason (``ResetEpisode.abort_reason``: ABORTED in flight,
NOT_FLOWN before release), so its status and the recording say how it ended; when the simulator
itself is gone, the bringup writes the verdict from what it last saw.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass

from lander_msgs.msg import EpisodeStatus, LanderState
from lander_msgs.srv import ResetEpisode
from rclpy.node import Node

from lander_core.types import FlightPhase, GuidanceStatus, Outcome
from lander_msgs_py import topics

#: (topic, node that must subscribe to it) pairs that make a connected graph.
REQUIRED_SUBSCRIBERS = (
    (topics.STATE.name, "control_node"),
    (topics.COMMAND.name, "sim_node"),
)
RECORDER_NODE = "recorder"
#: Longest wall wait for the simulator to answer a reset, s.
RESET_WAIT_S = 30.0
#: Longest wall wait for the simulator to end an episode it was asked to end, s.
ABORT_WAIT_S = 10.0
#: ``EpisodeStatus.GUIDANCE_UNKNOWN``: no release command seen.
GUIDANCE_UNKNOWN = 255


class SetupError(RuntimeError):
    """The graph did not come up (a node died, or never connected in time)."""


@dataclass
class EpisodeEnd:
    episode: int
    outcome: Outcome
    reason: str
    touchdown_speed_m_s: float
    miss_distance_m: float
    fuel_used_kg: float
    t_s: float
    stale_commands: int
    rejected_commands: int
    wall_time_s: float
    oversize_commands: int = 0
    clock_deadline_misses: int = 0  # fast mode: clock moves forced by the wall-clock deadline
    touchdown_vertical_speed_m_s: float = math.nan
    touchdown_horizontal_speed_m_s: float = math.nan
    touchdown_tilt_deg: float = math.nan
    max_tilt_in_flight_deg: float = math.nan
    miss_horizontal_m: float = math.nan  # horizontal part of miss_distance_m
    guidance_status: int = GUIDANCE_UNKNOWN  # GuidancePath.STATUS_* of the release command
    guidance_message: str = ""
    faults: str = ""  # the simulator's injected faults (lander_core.faults spelling)
    dropped_commands: int = 0
    frozen_states: int = 0
    judged_by: str = "simulator"  # "bringup": the simulator was gone, the bringup wrote it

    @property
    def landed(self) -> bool:
        return self.outcome is Outcome.LANDED

    @property
    def guidance_label(self) -> str:
        """The guidance status in words (``unknown`` when no command released the vehicle)."""
        try:
            return GuidanceStatus(self.guidance_status).label
        except ValueError:
            return "unknown"

    @classmethod
    def from_status(cls, status: EpisodeStatus, wall_time_s: float) -> EpisodeEnd:
        return cls(
            episode=status.episode,
            outcome=Outcome(status.outcome),
            reason=status.reason,
            touchdown_speed_m_s=status.touchdown_speed_m_s,
            miss_distance_m=status.miss_distance_m,
            fuel_used_kg=status.fuel_used_kg,
            t_s=status.t_s,
            stale_commands=status.stale_commands,
            rejected_commands=status.rejected_commands,
            wall_time_s=wall_time_s,
            oversize_commands=status.oversize_commands,
            clock_deadline_misses=status.clock_deadline_misses,
            touchdown_vertical_speed_m_s=status.touchdown_vertical_speed_m_s,
            touchdown_horizontal_speed_m_s=status.touchdown_horizontal_speed_m_s,
            touchdown_tilt_deg=status.touchdown_tilt_deg,
            max_tilt_in_flight_deg=status.max_tilt_in_flight_deg,
            miss_horizontal_m=status.miss_horizontal_m,
            guidance_status=status.guidance_status,
            guidance_message=status.guidance_message,
            faults=status.faults,
            dropped_commands=status.dropped_commands,
            frozen_states=status.frozen_states,
        )


class Orchestrator(Node):
    def __init__(
        self,
        *,
        progress: bool = True,
        run_token: str = "",
        links: tuple[tuple[str, str], ...] = (),
    ) -> None:
        super().__init__("bringup")
        self._progress = progress
        self._run_token = run_token  # carried by every reset request (lander_msgs_py.rosenv)
        self._links = tuple(links)  # more (topic, subscribing node) pairs to wait for
        self._tty = sys.stderr.isatty()
        self._state: LanderState | None = None
        self._status: dict[int, EpisodeStatus] = {}
        self._last_progress = 0.0
        self._plan_client = topics.client(self, topics.PLAN_PATH)
        self._reset_client = topics.client(self, topics.RESET)
        # the latest state is all it looks at: older unread ones are let go unread
        topics.subscription(self, topics.STATE, self._on_state, depth=1)
        topics.subscription(self, topics.STATUS, self._on_status)

    def _on_state(self, msg: LanderState) -> None:
        self._state = msg

    def _on_status(self, msg: EpisodeStatus) -> None:
        self._status[msg.episode] = msg

    # --- connection -------------------------------------------------------------------------

    def missing_links(self, *, recorder: bool) -> list[str]:
        """What is not connected yet, in words (empty: the graph is ready)."""
        missing = []
        if not self._plan_client.service_is_ready():
            missing.append(f"service {topics.PLAN_PATH.name}")
        if not self._reset_client.service_is_ready():
            missing.append(f"service {topics.RESET.name}")
        wanted = [*REQUIRED_SUBSCRIBERS, *self._links]
        if recorder:
            # the lander's own topics (``/clock`` exists in ``fast`` mode only)
            wanted += [(topic.name, RECORDER_NODE) for topic in topics.LANDER_TOPICS]
        for topic, node_name in wanted:
            names = {i.node_name for i in self.get_subscriptions_info_by_topic(topic)}
            if node_name not in names:
                missing.append(f"{node_name} on {topic}")
        return missing

    def wait_connected(self, executor, *, recorder: bool, timeout_s: float, alive) -> float:
        """Spin until connected; ``alive()`` raises if a child died. Returns the time taken."""
        start = time.monotonic()
        while True:
            alive()
            missing = self.missing_links(recorder=recorder)
            if not missing:
                return time.monotonic() - start
            if time.monotonic() - start > timeout_s:
                raise SetupError(
                    f"graph not connected after {timeout_s:g} s; missing: " + ", ".join(missing)
                )
            executor.spin_once(timeout_sec=0.05)

    # --- episodes ---------------------------------------------------------------------------

    def latest_state(self, episode: int) -> LanderState | None:
        """The latest state of ``episode`` received (None: none yet)."""
        msg = self._state
        return msg if msg is not None and msg.episode == episode else None

    def run_episode(
        self,
        executor,
        episode: int,
        *,
        scenario: str,
        timeout_s: float,
        watch=None,
        release_timeout_s: float = math.inf,
    ) -> EpisodeEnd:
        """Reset the simulator into ``episode`` and spin until its status says it ended.

        ``watch(state)`` (state: the latest of this episode, or None) is called on every turn and
        returns None to go on, or (a reason to end the episode now, whether the simulator is
        still there to end it).
        """
        start = time.monotonic()
        request = ResetEpisode.Request(
            episode=episode, scenario=scenario, run_token=self._run_token
        )
        future = self._reset_client.call_async(request)
        while not future.done():
            verdict = watch(None) if watch is not None else None
            if verdict is not None:
                return self._ended_by_bringup(episode, verdict[0], start, None)
            if time.monotonic() - start > RESET_WAIT_S:
                raise SetupError(
                    f"the simulator did not answer the reset request in {RESET_WAIT_S:g} s"
                )
            executor.spin_once(timeout_sec=0.05)
        response = future.result()
        if not response.success:
            raise SetupError(f"reset refused: {response.message}")
        while True:
            status = self._status.get(episode)
            if status is not None and status.phase == FlightPhase.ENDED:
                self._end_progress()
                return EpisodeEnd.from_status(status, time.monotonic() - start)
            state = self.latest_state(episode)
            verdict = watch(state) if watch is not None else None
            waited = time.monotonic() - start
            if verdict is None and waited > timeout_s:
                verdict = (f"did not end within {timeout_s:g} s of wall time", True)
            released = state is not None and state.phase != FlightPhase.WAITING
            if verdict is None and not released and waited > release_timeout_s:
                verdict = (
                    f"not released within {release_timeout_s:g} s of wall time: no command "
                    "from the controller",
                    True,
                )
            if verdict is not None:
                self._end_progress()
                reason, sim_alive = verdict
                if sim_alive:
                    return self.end_episode(executor, episode, reason, start)
                return self._ended_by_bringup(episode, reason, start, state)
            executor.spin_once(timeout_sec=0.02)
            self._show_progress(episode)

    def end_episode(
        self, executor, episode: int, reason: str, start: float, *, wait_s: float = ABORT_WAIT_S
    ) -> EpisodeEnd:
        """Ask the simulator to end ``episode`` with ``reason``; its verdict (or the bringup's,
        when it has not ended the episode within ``wait_s``). ``start``: the episode's start
        (wall, monotonic)."""
        request = ResetEpisode.Request(
            episode=episode, run_token=self._run_token, abort_reason=reason
        )
        future = self._reset_client.call_async(request)
        deadline = time.monotonic() + wait_s
        while time.monotonic() < deadline:
            status = self._status.get(episode)
            if status is not None and status.phase == FlightPhase.ENDED:
                return EpisodeEnd.from_status(status, time.monotonic() - start)
            if future.done() and not future.result().success:
                break  # refused: the bringup's own verdict below
            executor.spin_once(timeout_sec=0.02)
        return self._ended_by_bringup(episode, reason, start, self.latest_state(episode))

    def _ended_by_bringup(
        self, episode: int, reason: str, start: float, state: LanderState | None
    ) -> EpisodeEnd:
        """The verdict when the simulator cannot give one: from the last state seen."""
        released = state is not None and state.phase not in (
            FlightPhase.IDLE,
            FlightPhase.WAITING,
        )
        status = self._status.get(episode)
        end = EpisodeEnd(
            episode=episode,
            outcome=Outcome.ABORTED if released else Outcome.NOT_FLOWN,
            reason=reason,
            touchdown_speed_m_s=math.nan,
            miss_distance_m=math.nan,
            fuel_used_kg=math.nan,
            t_s=float(state.t_s) if state is not None else 0.0,
            stale_commands=0,
            rejected_commands=0,
            wall_time_s=time.monotonic() - start,
            judged_by="bringup",
        )
        if status is not None:  # the counts as last published
            for key in (
                "stale_commands", "rejected_commands", "guidance_status", "guidance_message",
                "faults", "dropped_commands", "frozen_states",
            ):  # fmt: skip
                setattr(end, key, getattr(status, key))
        return end

    def _show_progress(self, episode: int) -> None:
        msg = self._state
        now = time.monotonic()
        if not self._progress or msg is None or msg.episode != episode:
            return
        if now - self._last_progress < (0.1 if self._tty else 2.0):
            return
        self._last_progress = now
        speed = math.sqrt(msg.velocity.x**2 + msg.velocity.y**2 + msg.velocity.z**2)
        phase = FlightPhase(msg.phase).name.lower()
        line = (
            f"episode {episode}  t {msg.t_s:6.2f} s  z {msg.position.z:7.2f} m  "
            f"speed {speed:6.2f} m/s  propellant {msg.propellant_kg:7.1f} kg  {phase:<9}"
        )
        if self._tty:
            sys.stderr.write("\r" + line)
        else:
            sys.stderr.write(line + "\n")
        sys.stderr.flush()

    def _end_progress(self) -> None:
        if self._progress and self._tty:
            sys.stderr.write("\n")
            sys.stderr.flush()
