"""Replay a recording into the live graph (the current ROS_DOMAIN_ID), with its original timing.

    .venv/bin/python bringup/replay.py RUN.mcap [--rate R] [--loop] [--topics T ...]
                                       [--wait-subscribers S] [--quiet]

Every message is republished as the raw CDR bytes it was recorded as, through an rclpy
publisher of the recorded type (``Publisher.publish`` accepts ``bytes`` and sends them
unchanged), so ``lander-topic echo``, ``ros2 topic echo`` and plotting tools see the original
messages. Messages leave in log-time order, spaced by their log-time differences divided by
``--rate`` (:meth:`Replayer.schedule`); a progress line like ``run_all.py``'s shows how far the
playback is. Each topic is offered with the QoS recorded in its channel metadata
(:func:`lander_msgs_py.topics.publisher_policy`): reliable unless every recorded publisher was
best effort, transient-local (latched: the guidance path and the episode status) when a recorded
publisher was, so a late subscriber still gets the latest value.

``--wait-subscribers S`` holds playback until every topic has a matched subscriber (at most S
seconds), so that a viewer started just before the replay misses nothing.

Exit status: 0 when done (or interrupted), 2 when the recording cannot be read.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass

from lander_msgs_py import topics

#: Publisher depth when the recording does not say (rosbag2 records depth 0: unknown): the
#: graph's own, by kind of topic.
DEFAULT_DEPTH = topics.STREAM_DEPTH
LATCHED_DEFAULT_DEPTH = topics.LATCHED_DEPTH
#: Longest single wait between two messages while idling, s (keeps Ctrl-C responsive).
MAX_IDLE_S = 0.05
#: Longest wait at the end for reliable subscribers to acknowledge the last messages, s.
DRAIN_S = 2.0
#: Seconds between two progress lines when the output is not a terminal.
PROGRESS_PERIOD_S = 2.0


@dataclass(frozen=True)
class TopicPlan:
    topic: str
    type_name: str
    reliable: bool
    latched: bool
    depth: int


def plan_topic(info) -> TopicPlan:
    """The publisher settings of a recorded channel (``lander_analysis.recording.ChannelInfo``)."""
    from lander_analysis.mcap_record import parse_qos_yaml

    try:
        offered = parse_qos_yaml(info.metadata.get("offered_qos_profiles", ""))
    except ValueError:
        offered = []
    policy = topics.publisher_policy(offered)
    depths = [p.depth for p in offered if p.depth > 0]
    depth = max(depths) if depths else (LATCHED_DEFAULT_DEPTH if policy.latched else DEFAULT_DEPTH)
    return TopicPlan(info.topic, info.type_name, policy.reliable, policy.latched, depth)


@dataclass(frozen=True)
class Scheduled:
    """One message of the playback: when it leaves (s after the first), where, and its bytes."""

    due_s: float
    topic: str
    log_time_ns: int
    data: bytes


class Progress:
    """The live line of a playback, like ``run_all.py``'s: rewritten in place on a terminal, a
    line every few seconds otherwise (to standard error)."""

    def __init__(self, total_messages: int, *, stream=None) -> None:
        self.total = total_messages
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty()
        self._last = -math.inf

    def show(self, at_s: float, end_s: float, published: int, *, force: bool = False) -> None:
        now = time.monotonic()
        if not force and now - self._last < (0.1 if self.tty else PROGRESS_PERIOD_S):
            return
        self._last = now
        line = f"replay: {at_s:7.2f} / {end_s:.2f} s (wall), {published} / {self.total} messages"
        self.stream.write(("\r" + line) if self.tty else (line + "\n"))
        if force and self.tty:
            self.stream.write("\n")
        self.stream.flush()


class Replayer:
    """Publishers for the recorded topics and the timed republishing of their messages."""

    def __init__(
        self,
        node,
        raw,
        *,
        rate: float = 1.0,
        only: list[str] | None = None,
        clock=time.monotonic,
    ) -> None:
        if not rate > 0.0:
            raise ValueError(f"--rate must be > 0, not {rate}")
        self.node = node
        self.rate = rate
        self.clock = clock  # seconds, monotonic: the wall clock playback follows
        wanted = set(only) if only else None
        self.plans: dict[str, TopicPlan] = {}
        self.publishers = {}
        for info in raw.channels.values():
            if wanted is not None and info.topic not in wanted:
                continue
            if info.message_encoding != "cdr" or not info.type_name:
                node.get_logger().warning(f"skipping {info.topic}: not a cdr/ros2msg channel")
                continue
            plan = plan_topic(info)
            try:
                msg_type = topics.import_type(plan.type_name)
            except ValueError as exc:
                node.get_logger().warning(f"skipping {info.topic}: {exc}")
                continue
            qos = topics.QosPolicy(plan.reliable, plan.latched).qos(plan.depth)
            self.plans[info.topic] = plan
            self.publishers[info.topic] = node.create_publisher(msg_type, info.topic, qos)
        self.messages = [m for m in raw.messages if m.topic in self.publishers]
        self.published = 0

    def wait_for_subscribers(self, executor, timeout_s: float) -> bool:
        """Spins until every publisher has a matched subscriber, at most ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if all(p.get_subscription_count() > 0 for p in self.publishers.values()):
                return True
            executor.spin_once(timeout_sec=MAX_IDLE_S)
        return all(p.get_subscription_count() > 0 for p in self.publishers.values())

    def schedule(self) -> list[Scheduled]:
        """When each message leaves, in the order it leaves: seconds after the first one, its
        log-time offset divided by ``rate``."""
        if not self.messages:
            return []
        t0_log = self.messages[0].log_time_ns
        return [
            Scheduled((m.log_time_ns - t0_log) * 1e-9 / self.rate, m.topic, m.log_time_ns, m.data)
            for m in self.messages
        ]

    def play(self, executor, *, loop: bool = False, progress: Progress | None = None) -> int:
        """Publishes every message at its scheduled time; returns how many were published."""
        plan = self.schedule()
        if not plan:
            return 0
        while True:
            t0 = self.clock()
            for item in plan:
                due = t0 + item.due_s
                while (wait := due - self.clock()) > 0:
                    executor.spin_once(timeout_sec=min(wait, MAX_IDLE_S))
                    if progress is not None:
                        progress.show(self.clock() - t0, plan[-1].due_s, self.published)
                self.publishers[item.topic].publish(item.data)
                self.published += 1
            if progress is not None:
                progress.show(plan[-1].due_s, plan[-1].due_s, self.published, force=True)
            if not loop:
                return self.published

    def drain(self, timeout_s: float) -> bool:
        """Waits until reliable subscribers acknowledged everything (at most ``timeout_s``)."""
        from rclpy.duration import Duration

        deadline = time.monotonic() + timeout_s
        ok = True
        for topic, publisher in self.publishers.items():
            if not self.plans[topic].reliable:
                continue
            left = max(deadline - time.monotonic(), 0.0)
            ok &= publisher.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9)))
        return ok


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="replay.py", description="Republish a lander recording (MCAP) with its timing."
    )
    parser.add_argument("recording", help="a .mcap file")
    parser.add_argument(
        "--rate", type=float, default=1.0, help="playback speed factor (2: twice as fast)"
    )
    parser.add_argument("--loop", action="store_true", help="start again at the end, forever")
    parser.add_argument("--topics", nargs="+", metavar="TOPIC", help="replay only these topics")
    parser.add_argument(
        "--wait-subscribers",
        type=float,
        default=0.0,
        metavar="S",
        help="wait up to S seconds for a subscriber on every topic first",
    )
    parser.add_argument("--quiet", action="store_true", help="no live progress line")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if not args.rate > 0.0:
        print(f"replay: --rate must be > 0, not {args.rate}", file=sys.stderr)
        return 2
    from lander_analysis.recording import RecordingError, read_raw

    try:
        raw = read_raw(args.recording)
    except RecordingError as exc:
        print(f"replay: {exc}", file=sys.stderr)
        return 2

    from lander_msgs_py.node_main import run_node

    def replay(node, executor) -> None:
        replayer = Replayer(node, raw, rate=args.rate, only=args.topics)
        if args.wait_subscribers > 0 and not replayer.wait_for_subscribers(
            executor, args.wait_subscribers
        ):
            node.get_logger().warning("not every topic has a subscriber; replaying anyway")
        progress = None if args.quiet else Progress(len(replayer.messages))
        count = replayer.play(executor, loop=args.loop, progress=progress)
        replayer.drain(DRAIN_S)
        print(
            f"replay: published {count} messages on {len(replayer.publishers)} topics", flush=True
        )

    def make_node():
        import rclpy

        return rclpy.create_node("replay")

    return run_node(make_node, "replay", body=replay)


if __name__ == "__main__":
    sys.exit(main())
