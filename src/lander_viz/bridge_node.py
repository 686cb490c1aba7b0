"""``viz_bridge``: the lander topics again as standard messages, for generic ROS tools.

    python -m lander_viz.bridge_node --ros-args -p scenario:=table2-6 -p profile:=gfoldlander

Subscribes the graph's own topics (so it works as well beside ``bringup/replay.py`` as in a live
run) and publishes (names, types and QoS in :mod:`lander_msgs_py.topics`):

- on every state: ``/lander/odom`` (``nav_msgs/Odometry``), ``/lander/tf`` (world -> body,
  ``geometry_msgs/TransformStamped``) and, in flight with a path, ``/lander/tracking_error``;
- on every guidance path (latched): ``/lander/nav_path`` (``nav_msgs/Path``) and the vehicle
  markers ``/lander/markers/vehicle``, the pad under the path's last node;
- on every applied thrust and every desired wrench: ``/lander/markers/forces``.

Each output stream is published at most ``max_rate_hz`` times per wall second (30 by default:
plenty for a viewer, and in ``fast`` mode the bridge would otherwise work on every one of
hundreds of states a second); the lander's own topics keep every message.

Parameters: ``config/nodes/common.yaml`` (the scenario and profile to draw; the pad sits under the
scenario's target until a path arrives) and ``config/nodes/viz.yaml`` (rate, arrow sizes).
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np
from builtin_interfaces.msg import Time
from rclpy.node import Node

from lander_core.types import FlightPhase
from lander_msgs_py import topics
from lander_msgs_py.decode import msg_to_path, msg_to_state
from lander_msgs_py.node_main import run_node
from lander_msgs_py.params import COMMON_FILE, declare_from_file, run_choice
from lander_sim.config import SimConfig
from lander_viz import BRIDGE_NODE, messages
from lander_viz.scene import PARAMETER_FILE, VehicleScene, ViewConfig, body_pose, tracking

NODE_NAME = BRIDGE_NODE
#: A stream publishes when at least this fraction of its period has passed since its last one.
RATE_SLACK = 0.8


class BridgeNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__(NODE_NAME, **kwargs)
        params = declare_from_file(self, COMMON_FILE, PARAMETER_FILE)
        run = run_choice(params, NODE_NAME)
        self.scenario = run.scenario
        self.scene = VehicleScene.from_profile(
            run.profile,
            ViewConfig.from_mapping(params),
            rest_propellant_fraction=SimConfig().rest_propellant_fraction,
        )
        self.path = None
        self._path_start_s = 0.0  # episode time of the path's t_s = 0 (a re-plan starts later)
        self._target_m = np.asarray(run.scenario.target_pos_m, dtype=float)
        self._stamp = Time()
        self._thrust_total_n = math.nan
        self._residual_q_n = math.nan
        self._q_ref: np.ndarray | None = None  # attitude reference of the latest command
        self._command_episode = -1
        self._last: dict[str, float] = {}  # wall time of each stream's last message

        self._pubs = {t.name: topics.publisher(self, t) for t in topics.VIEW_TOPICS}
        topics.subscription(self, topics.STATE, self._on_state)
        topics.subscription(self, topics.APPLIED, self._on_applied)
        topics.subscription(self, topics.PATH, self._on_path)
        topics.subscription(self, topics.COMMAND, self._on_command)
        topics.subscription(self, topics.WRENCH, self._on_wrench)
        self._publish_vehicle()
        self.get_logger().info(
            f"drawing profile {run.profile_name}; publishing "
            + ", ".join(t.name for t in topics.VIEW_TOPICS)
        )

    def _publish(self, topic: topics.Topic, msg) -> None:
        self._pubs[topic.name].publish(msg)

    def _due(self, stream: str) -> bool:
        """Whether ``stream`` may publish now (``max_rate_hz``, wall clock; the lander's own
        topics are not limited, only what the bridge makes of them)."""
        period = self.scene.config.min_period_s
        if period == 0.0:
            return True
        now = time.monotonic()
        # a little slack, so a 30 Hz input is not thinned by timer jitter
        if now - self._last.get(stream, -math.inf) < RATE_SLACK * period:
            return False
        self._last[stream] = now
        return True

    def _publish_vehicle(self) -> None:
        markers = messages.vehicle_markers(self.scene, self._target_m, self._stamp)
        self._publish(topics.VEHICLE_MARKERS, markers)

    # --- callbacks ----------------------------------------------------------------------------

    def _on_state(self, msg) -> None:
        self._stamp = msg.header.stamp
        if not self._due("state"):
            return
        state = msg_to_state(msg)
        pose = body_pose(state)
        self._publish(topics.ODOMETRY, messages.odometry_msg(pose, self._stamp))
        self._publish(topics.BODY_TRANSFORM, messages.transform_msg(pose, self._stamp))
        in_flight = msg.phase in (FlightPhase.FLYING, FlightPhase.TOUCHDOWN)
        if self.path is not None and in_flight:
            tracking_msg = messages.tracking_msg(
                tracking(state, self.path, start_s=self._path_start_s, q_ref=self._q_ref),
                episode=msg.episode,
                tick=msg.tick,
                t_s=msg.t_s,
                thrust_total_n=self._thrust_total_n,
                residual_q_n=self._residual_q_n,
                stamp=self._stamp,
            )
            self._publish(topics.TRACKING, tracking_msg)

    def _on_applied(self, msg) -> None:
        upper, lower = np.asarray(msg.upper_n), np.asarray(msg.lower_n)
        self._thrust_total_n = float(upper.sum() + lower.sum())
        if not self._due("thrust"):
            return
        markers = messages.thrust_markers(self.scene, upper, lower, msg.header.stamp)
        self._publish(topics.FORCE_MARKERS, markers)

    def _on_command(self, msg) -> None:
        self._residual_q_n = float(msg.residual_q_n)
        q_ref = np.asarray(msg.attitude_ref, dtype=float)
        if msg.episode != self._command_episode:
            self._command_episode, self._q_ref = msg.episode, None
        if np.all(np.isfinite(q_ref)) and abs(float(np.linalg.norm(q_ref)) - 1.0) < 1e-3:
            self._q_ref = q_ref  # a command that carries none keeps the one before

    def _on_wrench(self, msg) -> None:
        if not self._due("wrench"):
            return
        w = msg.wrench
        markers = messages.wrench_markers(
            self.scene,
            np.array([w.force.x, w.force.y, w.force.z]),
            np.array([w.torque.x, w.torque.y, w.torque.z]),
            msg.header.stamp,
        )
        self._publish(topics.FORCE_MARKERS, markers)

    def _on_path(self, msg) -> None:
        try:
            path = msg_to_path(msg)
        except ValueError as exc:  # a failed plan: no path in force
            self.get_logger().warning(f"guidance path not drawn: {exc}")
            self.path = None
            self._publish(topics.NAV_PATH, messages.nav_path_msg(None, msg.header.stamp))
            return
        self.path = path
        self._path_start_s = float(getattr(msg, "start_time_s", 0.0))  # a re-plan's start
        self._target_m = np.asarray(path.pos_world_m[-1], dtype=float)
        self._publish(topics.NAV_PATH, messages.nav_path_msg(path, msg.header.stamp))
        self._publish_vehicle()


def main(args: list[str] | None = None) -> int:
    return run_node(BridgeNode, NODE_NAME, args)


if __name__ == "__main__":
    sys.exit(main())
