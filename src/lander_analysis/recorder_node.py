"""``recorder``: writes the lander topics, raw, into one MCAP file per run.

    python -m lander_analysis.recorder_node --ros-args -p output_path:=run.mcap

Parameters (read once at start):

- ``output_path`` (string, required): the ``.mcap`` file to write (its folder is created);
- ``topics`` (string array): the topics to record; default: every lander topic and ``/clock``;
- ``wait_for`` (string array): the topics whose publishers must be matched before the recorder
  reports ready; default: the lander's own topics (``/clock`` exists in ``fast`` mode only);
- ``chunk_size_bytes`` (int), ``max_chunk_age_s`` (float), ``compression`` (``zstd``, ``lz4``,
  ``none``): see :class:`lander_analysis.mcap_record.WriterConfig`.

A topic is subscribed as soon as a publisher of it is discovered, with the type the graph
reports and a QoS compatible with every publisher seen then
(:func:`lander_msgs_py.topics.subscription_policy`): reliable when all publishers are reliable,
transient-local when all are (so latched data such as the guidance path and the episode status
arrives even when it was published before the recorder started). The offered QoS of those
publishers goes into the channel metadata.

Readiness: once every ``wait_for`` topic has a subscription with at least one matched publisher,
the node prints the single line ``recorder: ready`` to stdout (flushed). A bringup starts the
recorder with ``stdout=PIPE`` and reads lines until that one appears (with a timeout) before it
releases the vehicle; nothing needs a fixed sleep.

Stopping: SIGINT or SIGTERM. Either ends the spin of the shared node main
(:func:`lander_msgs_py.node_main.run_node`); destroying the node then writes every message still
queued in its subscriptions, finishes the file (last chunk, summary) and prints
``recorder: closed <path> (<n> messages)``. A SIGKILL leaves a file without summary whose
complete chunks are still readable with a streaming reader (see ``recording.py``).
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field

from rclpy.node import Node

from lander_analysis.mcap_record import McapRecordWriter, QosProfile, WriterConfig
from lander_core.validate import ConfigError
from lander_msgs_py import topics
from lander_msgs_py.executors import GatheringExecutor
from lander_msgs_py.node_main import run_node
from lander_msgs_py.params import declare_from_file

#: What is recorded by default: every topic of the graph.
DEFAULT_TOPICS = topics.names(topics.ALL_TOPICS)
#: What must be matched before the recorder is ready: the lander's own topics (``/clock``
#: exists in ``fast`` mode only).
DEFAULT_WAIT_FOR = topics.names(topics.LANDER_TOPICS)

READY_LINE = "recorder: ready"

#: Subscription queue depth: deep enough to ride out a slow disk write at 60 Hz.
SUBSCRIPTION_DEPTH = 100
#: How often the graph is looked at for new publishers, and open chunks for their age, s.
DISCOVERY_PERIOD_S = 0.1
CHUNK_AGE_CHECK_PERIOD_S = 0.1


@dataclass(frozen=True)
class RecorderConfig:
    output_path: str
    topics: tuple[str, ...] = DEFAULT_TOPICS
    wait_for: tuple[str, ...] = DEFAULT_WAIT_FOR
    writer: WriterConfig = field(default_factory=WriterConfig)

    def __post_init__(self) -> None:
        if not self.output_path:
            raise ConfigError("parameter output_path must name the .mcap file to write")
        if not self.topics:
            raise ConfigError("parameter topics must list at least one topic")
        for topic in (*self.topics, *self.wait_for):
            if not topic.startswith("/"):
                raise ConfigError(f"topic {topic!r} must be absolute (start with '/')")
        missing = [t for t in self.wait_for if t not in self.topics]
        if missing:
            raise ConfigError(f"parameter wait_for names topics that are not recorded: {missing}")


def offered_profile(qos) -> QosProfile:
    """A publisher's offered rclpy QoS as a :class:`QosProfile`."""

    def ns(duration) -> int | None:
        value = duration.nanoseconds
        return None if value <= 0 or value >= 2**63 - 1 else int(value)

    return QosProfile(
        reliability=qos.reliability.name.lower(),
        durability=qos.durability.name.lower(),
        history=qos.history.name.lower(),
        depth=int(qos.depth),
        liveliness=qos.liveliness.name.lower(),
        deadline_ns=ns(qos.deadline),
        lifespan_ns=ns(qos.lifespan),
        liveliness_lease_duration_ns=ns(qos.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(qos.avoid_ros_namespace_conventions),
    )


class RecorderNode(Node):
    """Subscribes raw to the wanted topics and hands every message to the MCAP writer."""

    def __init__(self, **kwargs) -> None:
        super().__init__("recorder", **kwargs)
        self.config = self._read_config()
        self.writer = McapRecordWriter(self.config.output_path, self.config.writer)
        self._recorded: dict[str, object] = {}  # topic -> subscription
        self.ready = False
        self.get_logger().info(
            f"recording {', '.join(self.config.topics)} into {self.config.output_path}"
        )
        self._discovery_timer = self.create_timer(DISCOVERY_PERIOD_S, self._discover)
        self._chunk_timer = self.create_timer(CHUNK_AGE_CHECK_PERIOD_S, self._age_chunks)

    def _read_config(self) -> RecorderConfig:
        declare_from_file(self, "recorder")
        # The topic lists come from lander_msgs_py.topics, not from the file.
        self.declare_parameter("topics", list(DEFAULT_TOPICS))
        self.declare_parameter("wait_for", list(DEFAULT_WAIT_FOR))

        def strings(name: str) -> tuple[str, ...]:
            value = self.get_parameter(name).value
            return tuple(str(v) for v in (value or ()) if str(v))

        return RecorderConfig(
            output_path=str(self.get_parameter("output_path").value),
            topics=strings("topics"),
            wait_for=strings("wait_for"),
            writer=WriterConfig(
                chunk_size_bytes=int(self.get_parameter("chunk_size_bytes").value),
                max_chunk_age_s=float(self.get_parameter("max_chunk_age_s").value),
                compression=str(self.get_parameter("compression").value),
            ),
        )

    # graph

    def _discover(self) -> None:
        for topic in self.config.topics:
            if topic not in self._recorded:
                self._try_subscribe(topic)
        if not self.ready and all(
            topic in self._recorded and self._recorded[topic].get_publisher_count() > 0
            for topic in self.config.wait_for
        ):
            self.ready = True
            print(READY_LINE, flush=True)
            self.get_logger().info("all wanted topics matched: ready")

    def _try_subscribe(self, topic: str) -> None:
        infos = self.get_publishers_info_by_topic(topic)
        if not infos:
            return
        type_name = infos[0].topic_type
        if any(i.topic_type != type_name for i in infos):
            self.get_logger().warning(
                f"{topic} has publishers of several types; recording {type_name}"
            )
        offered = [offered_profile(i.qos_profile) for i in infos if i.topic_type == type_name]
        try:
            msg_type = topics.import_type(type_name)
            self.writer.add_channel(topic, type_name, offered)
        except (LookupError, ValueError) as exc:
            self.get_logger().error(f"cannot record {topic} ({type_name}): {exc}")
            self._recorded[topic] = _Unrecordable()
            return

        def on_message(data: bytes, info: dict, topic: str = topic) -> None:
            self._on_message(topic, data, info)
            self._drain(topic)

        qos = topics.subscription_policy(offered).qos(SUBSCRIPTION_DEPTH)
        self._recorded[topic] = self.create_subscription(msg_type, topic, on_message, qos, raw=True)
        self.get_logger().info(f"subscribed to {topic} [{type_name}]")

    # data

    def _on_message(self, topic: str, data: bytes, info: dict) -> None:
        publish_ns = info.get("source_timestamp") if isinstance(info, dict) else None
        self.writer.write(topic, data, time.time_ns(), publish_ns)

    def _drain(self, topic: str) -> None:
        """Write every further message ``topic`` has queued: the executor takes one per wait,
        and it waits once per :data:`lander_msgs_py.executors.GATHER_S`."""
        sub = self._recorded.get(topic)
        if sub is None or isinstance(sub, _Unrecordable):
            return
        with sub.handle:
            while (taken := sub.handle.take_message(sub.msg_type, True)) is not None:
                self._on_message(topic, *taken)

    def _age_chunks(self) -> None:
        self.writer.flush_if_older(time.time_ns())

    def close_recording(self) -> None:
        """Writes what every subscription still has queued, then finishes the file (idempotent).

        A stop by signal ends the spin between two waits, often with messages received but not
        yet taken (an episode's last state and status among them); they are taken here. Taking
        works after the signal has shut the context down."""
        if hasattr(self, "writer") and not self.writer.closed:
            for topic in self._recorded:
                self._drain(topic)
            self.writer.close()
            print(
                f"recorder: closed {self.writer.path} ({self.writer.message_count} messages)",
                flush=True,
            )

    def destroy_node(self):
        self.close_recording()
        return super().destroy_node()


class _Unrecordable:
    """Stands in for the subscription of a topic that cannot be recorded."""

    def get_publisher_count(self) -> int:
        return 0


def main(argv: list[str] | None = None) -> int:
    return run_node(RecorderNode, "recorder", argv, executor=GatheringExecutor)


if __name__ == "__main__":
    sys.exit(main())

__all__ = ["READY_LINE", "RecorderConfig", "RecorderNode", "main"]
