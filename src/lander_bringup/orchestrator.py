"""The bringup's own node: waits until the graph is really connected, then drives episodes.

Connected means: the plan and reset services answer, the controller and the recorder subscribe to
the state, the simulator and the recorder subscribe to the commands. Nothing waits a fixed time.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass

from lander_msgs.msg import EpisodeStatus, LanderState
from lander_msgs.srv import ResetEpisode
from rclpy.node import Node

from lander_core.types import FlightPhase, Outcome
from lander_msgs_py import topics

#: (topic, node that must subscribe to it) pairs that make a connected graph.
REQUIRED_SUBSCRIBERS = (
    (topics.STATE.name, "control_node"),
    (topics.COMMAND.name, "sim_node"),
)
RECORDER_NODE = "recorder"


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

    @property
    def landed(self) -> bool:
        return self.outcome is Outcome.LANDED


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
        topics.subscription(self, topics.STATE, self._on_state)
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

    def run_episode(
        self, executor, episode: int, *, scenario: str, timeout_s: float, alive
    ) -> EpisodeEnd:
        """Reset the simulator into ``episode`` and spin until its status says it ended."""
        start = time.monotonic()
        request = ResetEpisode.Request(
            episode=episode, scenario=scenario, run_token=self._run_token
        )
        future = self._reset_client.call_async(request)
        while not future.done():
            alive()
            if time.monotonic() - start > 30.0:
                raise SetupError("the simulator did not answer the reset request in 30 s")
            executor.spin_once(timeout_sec=0.05)
        response = future.result()
        if not response.success:
            raise SetupError(f"reset refused: {response.message}")
        while True:
            alive()
            status = self._status.get(episode)
            if status is not None and status.phase == FlightPhase.ENDED:
                self._end_progress()
                return EpisodeEnd(
                    episode=episode,
                    outcome=Outcome(status.outcome),
                    reason=status.reason,
                    touchdown_speed_m_s=status.touchdown_speed_m_s,
                    miss_distance_m=status.miss_distance_m,
                    fuel_used_kg=status.fuel_used_kg,
                    t_s=status.t_s,
                    stale_commands=status.stale_commands,
                    rejected_commands=status.rejected_commands,
                    wall_time_s=time.monotonic() - start,
                    oversize_commands=status.oversize_commands,
                    clock_deadline_misses=status.clock_deadline_misses,
                    touchdown_vertical_speed_m_s=status.touchdown_vertical_speed_m_s,
                    touchdown_horizontal_speed_m_s=status.touchdown_horizontal_speed_m_s,
                    touchdown_tilt_deg=status.touchdown_tilt_deg,
                    max_tilt_in_flight_deg=status.max_tilt_in_flight_deg,
                )
            if time.monotonic() - start > timeout_s:
                self._end_progress()
                raise SetupError(
                    f"episode {episode} did not end within {timeout_s:g} s of wall time"
                )
            executor.spin_once(timeout_sec=0.02)
            self._show_progress(episode)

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
