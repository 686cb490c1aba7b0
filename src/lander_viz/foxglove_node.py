"""``foxglove_server``: the graph's topics served live to the Foxglove app (``foxglove-sdk``).

    python -m lander_viz.foxglove_node --ros-args -p port:=8765 [-p host:=127.0.0.1]

A Foxglove WebSocket server (the SDK's, bound to ``host``, 127.0.0.1 by default) with one channel
per topic of the graph (:data:`lander_msgs_py.topics.ALL_TOPICS`, or the ``topics`` parameter).
Every message is forwarded as the CDR bytes it travelled as, with the complete ``ros2msg`` schema
the recorder writes (:func:`lander_analysis.mcap_record.schema_text`), so the app decodes the
lander's own types as well as the standard ones. The channels of the graph's own topics are
advertised from the start; a topic is subscribed once a publisher of it is discovered, with a
QoS compatible with every publisher (as the recorder does). The latest message of a latched
topic (the guidance path, the vehicle markers, ...) is sent again once a second to the clients
subscribed to it, so a viewer that connects late still draws the vehicle.

Once listening, it prints ``foxglove: listening on ws://HOST:PORT`` (the port actually bound,
useful with ``port:=0``). Parameters: ``config/nodes/foxglove.yaml``.
"""

from __future__ import annotations

import sys
import threading
import time
from dataclasses import dataclass, field

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from lander_core.validate import ConfigError
from lander_msgs_py import topics
from lander_msgs_py.node_main import run_node
from lander_msgs_py.params import declare_from_file

NODE_NAME = "foxglove_server"
PARAMETER_FILE = "foxglove"
LISTENING_PREFIX = "foxglove: listening on "
#: How often the graph is looked at for new publishers, s.
DISCOVERY_PERIOD_S = 0.2
SUBSCRIPTION_DEPTH = 100
#: How often the latest message of every latched topic is sent again to the clients, s (wall).
LATCHED_RESEND_S = 1.0
DEFAULT_TOPICS = topics.names(topics.ALL_TOPICS)


@dataclass(frozen=True)
class FoxgloveConfig:
    host: str
    port: int
    topics: tuple[str, ...] = DEFAULT_TOPICS

    def __post_init__(self) -> None:
        if not self.host:
            raise ConfigError(f"{PARAMETER_FILE}.host: must name an address, e.g. 127.0.0.1")
        if not 0 <= self.port <= 65535:
            raise ConfigError(f"{PARAMETER_FILE}.port: must be in 0-65535, got {self.port}")


@dataclass
class _Forward:
    """One topic's Foxglove channel and, when the topic is latched, its latest message."""

    channel: object
    type_name: str
    latched: bool
    latest: bytes | None = None
    lock: threading.Lock = field(default_factory=threading.Lock)


class FoxgloveNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__(NODE_NAME, **kwargs)
        import foxglove

        declare_from_file(self, PARAMETER_FILE)
        self.declare_parameter("topics", list(DEFAULT_TOPICS))
        self.config = FoxgloveConfig(
            host=str(self.get_parameter("host").value),
            port=int(self.get_parameter("port").value),
            topics=tuple(str(t) for t in self.get_parameter("topics").value or () if str(t)),
        )
        self._forwards: dict[str, _Forward] = {}
        self._served: dict[str, object] = {}
        # The channels of the graph's own topics exist before the server listens: a channel
        # created while a client connects can be advertised to it and then be unknown to the
        # server when that client subscribes (seen with foxglove-sdk 0.30).
        known = {t.name: t for t in topics.ALL_TOPICS}
        for topic in self.config.topics:
            if topic in known:
                try:
                    self._channel(topic, known[topic].type_name, latched=known[topic].latched)
                except LookupError as exc:  # its interface is not installed
                    self.get_logger().error(f"cannot serve {topic}: {exc}")
                    self._served[topic] = None
        self.server = foxglove.start_server(
            name="lander",
            host=self.config.host,
            port=self.config.port,
        )
        print(f"{LISTENING_PREFIX}{self.url}", flush=True)
        self.get_logger().info(f"serving {', '.join(self.config.topics)} on {self.url}")
        self.create_timer(DISCOVERY_PERIOD_S, self._discover)
        wall = Clock(clock_type=ClockType.STEADY_TIME)  # also under use_sim_time
        self.create_timer(LATCHED_RESEND_S, self._resend_all_latched, clock=wall)

    @property
    def url(self) -> str:
        return f"ws://{self.config.host}:{self.server.port}"

    # --- graph --------------------------------------------------------------------------------

    def _discover(self) -> None:
        for topic in self.config.topics:
            if topic not in self._served:
                self._try_forward(topic)

    def _try_forward(self, topic: str) -> None:
        from lander_analysis.recorder_node import offered_profile

        infos = self.get_publishers_info_by_topic(topic)
        if not infos:
            return
        type_name = infos[0].topic_type
        offered = [offered_profile(i.qos_profile) for i in infos if i.topic_type == type_name]
        forward = self._forwards.get(topic)
        if forward is not None and forward.type_name != type_name:
            self.get_logger().error(
                f"cannot serve {topic}: published as {type_name}, not {forward.type_name}"
            )
            self._served[topic] = None
            return
        policy = topics.subscription_policy(offered)
        try:
            msg_type = topics.import_type(type_name)
            if forward is None:
                forward = self._channel(topic, type_name, latched=policy.latched)
        except (LookupError, ValueError) as exc:
            self.get_logger().error(f"cannot serve {topic} ({type_name}): {exc}")
            self._served[topic] = None
            return
        forward.latched = policy.latched

        def on_message(data: bytes, forward: _Forward = forward) -> None:
            self._on_message(forward, data)

        self._served[topic] = self.create_subscription(
            msg_type, topic, on_message, policy.qos(SUBSCRIPTION_DEPTH), raw=True
        )
        self.get_logger().info(f"serving {topic} [{type_name}]")

    def _channel(self, topic: str, type_name: str, *, latched: bool) -> _Forward:
        """The Foxglove channel of ``topic``: CDR messages with the complete ros2msg schema."""
        from foxglove import Channel, Schema

        from lander_analysis.mcap_record import schema_text

        schema = Schema(name=type_name, encoding="ros2msg", data=schema_text(type_name).encode())
        channel = Channel(topic, message_encoding="cdr", schema=schema)
        forward = _Forward(channel, type_name, latched)
        self._forwards[topic] = forward
        return forward

    # --- data ---------------------------------------------------------------------------------

    @staticmethod
    def _on_message(forward: _Forward, data: bytes) -> None:
        data = bytes(data)
        if forward.latched:
            with forward.lock:
                forward.latest = data
        forward.channel.log(data, log_time=time.time_ns())

    def resend_latched(self, topic: str) -> None:
        """Send the latest message of a latched ``topic`` again, if a client subscribes to it."""
        forward = self._forwards.get(topic)
        if forward is None or not forward.latched:
            return
        with forward.lock:
            data = forward.latest
        if data is not None and forward.channel.has_sinks():
            forward.channel.log(data, log_time=time.time_ns())

    def _resend_all_latched(self) -> None:
        # From a timer on this thread rather than from the server's subscribe callback (which
        # runs on the server's own thread, against this one's logging); a late client waits at
        # most one period for the latched messages.
        for topic in list(self._forwards):
            self.resend_latched(topic)

    def destroy_node(self):
        if getattr(self, "server", None) is not None:
            self.server.stop()
            self.server = None
        return super().destroy_node()


def main(args: list[str] | None = None) -> int:
    return run_node(FoxgloveNode, NODE_NAME, args)


if __name__ == "__main__":
    sys.exit(main())
