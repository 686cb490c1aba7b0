"""The names of the lander graph: every topic and service, its type, and the QoS it travels with.

Every node, the recorder, the bringup, the topic tool, the replay and the tests take their names
from here, so a topic is renamed in one place. Importing this module does not import rclpy: names
and type names are plain strings, and the rclpy objects (QoS profiles, message classes) are made
on request.

Two kinds of topic, one QoS each:

- streams (state, commands, applied thrust, the controller's timing, ``/clock``): reliable,
  volatile, the last ``STREAM_DEPTH`` messages kept;
- latched (the guidance path, the episode status): reliable, transient-local, the last message
  kept, so a subscriber that joins late still receives the latest value.

A tool that subscribes to a topic it does not own (the recorder, ``lander-topic``) or republishes
one (the replay) cannot know the QoS in advance: it adapts to what the publishers offer, with
:func:`subscription_policy` and :func:`publisher_policy`.

The graph's own publishers and subscriptions (:func:`publisher`, :func:`subscription`) are made
without rclpy's default QoS-event handlers (a warning on an incompatible QoS or type): their QoS
is this module's on both ends, and each handler is one more entity rclpy's executor adds to its
wait set on every wait, in Python; two per endpoint made about a quarter of the simulator's and
the controller's CPU per simulator tick in fast mode. A tool meeting foreign endpoints asks for
them (``qos_warnings=True``).
"""

from __future__ import annotations

import importlib
from collections.abc import Sequence
from dataclasses import dataclass

#: Messages a stream keeps for a slow subscriber; a latched topic keeps only its latest message.
STREAM_DEPTH = 10
LATCHED_DEPTH = 1


@dataclass(frozen=True)
class Topic:
    """A topic of the graph: its name, its message type (``pkg/msg/Type``) and its kind."""

    name: str
    type_name: str
    latched: bool = False

    @property
    def depth(self) -> int:
        return LATCHED_DEPTH if self.latched else STREAM_DEPTH

    def msg_type(self):
        """The generated message class (needs the interfaces built)."""
        return import_type(self.type_name)

    def qos(self):
        """The rclpy QoS profile the topic's publishers and subscribers use."""
        return QosPolicy(reliable=True, latched=self.latched).qos(self.depth)


@dataclass(frozen=True)
class Service:
    """A service of the graph: its name and its type (``pkg/srv/Type``)."""

    name: str
    type_name: str

    def srv_type(self):
        return import_type(self.type_name)


STATE = Topic("/lander/state", "lander_msgs/msg/LanderState")
COMMAND = Topic("/lander/thrust_cmd", "lander_msgs/msg/ThrustCommand")
APPLIED = Topic("/lander/thrust_applied", "lander_msgs/msg/AppliedThrust")
PATH = Topic("/lander/guidance/path", "lander_msgs/msg/GuidancePath", latched=True)
STATUS = Topic("/lander/episode_status", "lander_msgs/msg/EpisodeStatus", latched=True)
#: the controller's timing reports: deadline misses, and the simulator's fast-mode clock barrier
TIMING = Topic("/lander/control/timing", "lander_msgs/msg/ControlTiming")
CLOCK = Topic("/clock", "rosgraph_msgs/msg/Clock")  # simulation time, ``fast`` mode only
#: The controller's desired body-frame wrench about its centre-of-mass estimate, each tick.
WRENCH = Topic("/lander/control/wrench", "geometry_msgs/msg/WrenchStamped")

# Standard messages for generic ROS tools (Foxglove, PlotJuggler, rviz-like 3D views), published
# by the bridge (``lander_viz.bridge_node``) from the topics above. Frames: ``world`` (Z up) and
# ``body`` (origin O_b at the middle of the body's major axis; the centre of mass is at
# ``LanderState.com_body`` in it).
ODOMETRY = Topic("/lander/odom", "nav_msgs/msg/Odometry")  # pose of ``body`` in ``world``
#: world -> body. tf2_msgs is not installable from PyPI; Foxglove's 3D panel also reads
#: transforms from ``geometry_msgs/TransformStamped`` topics.
BODY_TRANSFORM = Topic("/lander/tf", "geometry_msgs/msg/TransformStamped")
NAV_PATH = Topic("/lander/nav_path", "nav_msgs/msg/Path", latched=True)  # the path in force
#: body, legs and pad, sized from the profile (sent again when the path changes)
VEHICLE_MARKERS = Topic(
    "/lander/markers/vehicle", "visualization_msgs/msg/MarkerArray", latched=True
)
#: one arrow per thruster scaled by its applied thrust, and the desired wrench
FORCE_MARKERS = Topic("/lander/markers/forces", "visualization_msgs/msg/MarkerArray")
#: position, velocity and attitude errors against the path, with thrust and |Q|, for plots
TRACKING = Topic("/lander/tracking_error", "lander_msgs/msg/TrackingError")

#: The lander's own topics: published in every mode, recorded and analysed.
LANDER_TOPICS = (STATE, COMMAND, APPLIED, PATH, STATUS, TIMING)
#: What the bridge publishes.
VIEW_TOPICS = (ODOMETRY, BODY_TRANSFORM, NAV_PATH, VEHICLE_MARKERS, FORCE_MARKERS, TRACKING)
#: Every topic of the graph (what a recording holds by default).
ALL_TOPICS = (*LANDER_TOPICS, WRENCH, *VIEW_TOPICS, CLOCK)

PLAN_PATH = Service("/lander/plan_path", "lander_msgs/srv/PlanPath")
RESET = Service("/lander/sim/reset", "lander_msgs/srv/ResetEpisode")


def names(topics: Sequence[Topic]) -> tuple[str, ...]:
    return tuple(t.name for t in topics)


def publisher(node, topic: Topic, *, qos_warnings: bool = False):
    """A publisher of ``topic`` on ``node``, with the topic's type and QoS (and rclpy's default
    QoS-event warnings only with ``qos_warnings``: see the module doc)."""
    from rclpy.event_handler import PublisherEventCallbacks

    events = None if qos_warnings else PublisherEventCallbacks(use_default_callbacks=False)
    return node.create_publisher(topic.msg_type(), topic.name, topic.qos(), event_callbacks=events)


def subscription(
    node, topic: Topic, callback, *, depth: int | None = None, qos_warnings: bool = False, **kwargs
):
    """A subscription of ``node`` to ``topic``, with the topic's type and QoS (``depth``: keep
    only that many unread messages, for a subscriber that wants the latest only; rclpy's default
    QoS-event warnings only with ``qos_warnings``)."""
    from rclpy.event_handler import SubscriptionEventCallbacks

    qos = topic.qos()
    if depth is not None:
        qos = QosPolicy(reliable=True, latched=topic.latched).qos(depth)
    if not qos_warnings:
        quiet = SubscriptionEventCallbacks(use_default_callbacks=False)
        kwargs.setdefault("event_callbacks", quiet)
    return node.create_subscription(topic.msg_type(), topic.name, callback, qos, **kwargs)


def client(node, service: Service):
    """A client of ``service`` on ``node``."""
    return node.create_client(service.srv_type(), service.name)


def server(node, service: Service, callback):
    """``node`` serving ``service`` with ``callback``."""
    return node.create_service(service.srv_type(), service.name, callback)


def import_type(type_name: str):
    """``pkg/msg/Type`` or ``pkg/srv/Type`` -> the generated class.

    Raises ValueError naming the type when it is malformed or not installed.
    """
    parts = type_name.split("/")
    if len(parts) != 3 or parts[1] not in ("msg", "srv") or not all(parts):
        raise ValueError(f"type {type_name!r}: expected 'package/msg/Type' or 'package/srv/Type'")
    package, kind, name = parts
    try:
        return getattr(importlib.import_module(f"{package}.{kind}"), name)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"type {type_name!r} is not installed: {exc}") from exc


# --- QoS ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class QosPolicy:
    """What a topic's QoS promises: reliable or best effort, latched (transient-local) or not."""

    reliable: bool = True
    latched: bool = False

    def qos(self, depth: int):
        """The rclpy QoS profile: keep the last ``depth`` messages."""
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

        return QoSProfile(
            depth=depth,
            reliability=(
                ReliabilityPolicy.RELIABLE if self.reliable else ReliabilityPolicy.BEST_EFFORT
            ),
            durability=(
                DurabilityPolicy.TRANSIENT_LOCAL if self.latched else DurabilityPolicy.VOLATILE
            ),
        )


def _policy(value) -> str:
    """A QoS policy value as its lower-case name: rclpy enums and plain strings alike."""
    return value if isinstance(value, str) else value.name.lower()


def subscription_policy(offered: Sequence) -> QosPolicy:
    """How to subscribe to a topic whose publishers offer ``offered``.

    ``offered`` holds one profile per publisher: rclpy's ``TopicEndpointInfo.qos_profile``, or any
    object with ``reliability`` and ``durability`` (enums or their lower-case names).

    A subscription matches a publisher only if it asks for no more than the publisher offers: a
    reliable request does not match a best-effort publisher, and a transient-local request does
    not match a volatile one (the pair is incompatible and nothing at all is delivered). So the
    subscription is reliable only when every publisher is, and latched (it also receives what was
    published before it joined) only when every publisher is: one volatile publisher makes it
    volatile, since asking for more would lose that publisher altogether. With no publisher known
    it is reliable and volatile.
    """
    reliable = all(_policy(p.reliability) == "reliable" for p in offered)
    latched = bool(offered) and all(_policy(p.durability) == "transient_local" for p in offered)
    return QosPolicy(reliable=reliable, latched=latched)


def publisher_policy(offered: Sequence) -> QosPolicy:
    """How to republish a topic that was offered with ``offered`` (a replay of a recording).

    The mirror image of :func:`subscription_policy`: a publisher that offers more than a
    subscriber asks for still matches it, so a replay offers the most that any recorded publisher
    offered: latched when one of them was, reliable unless every one was best effort (or when
    nothing is known).
    """
    latched = any(_policy(p.durability) == "transient_local" for p in offered)
    reliable = not offered or any(_policy(p.reliability) != "best_effort" for p in offered)
    return QosPolicy(reliable=reliable, latched=latched)
