"""``lander-topic``: see the graph without ros2cli (which is not installable from PyPI).

    lander-topic list [-t]                 topics and their types
    lander-topic echo TOPIC [--once] [-n N] [--no-arr]
                                           messages as YAML, in the layout of ``ros2 topic echo``
    lander-topic hz TOPIC [-w WINDOW] [-n N]
                                           publishing rate, like ``ros2 topic hz``

The environment decides the graph it looks at (``ROS_DOMAIN_ID``; discovery defaults to
LOCALHOST). Exit status: 0 on success, 1 when the topic never appeared in time, 2 usage errors.
"""

from __future__ import annotations

import argparse
import difflib
import math
import statistics
import sys
import time

from lander_msgs_py import topics
from lander_msgs_py.node_main import run_node
from lander_msgs_py.yaml_echo import message_to_yaml

#: Subscription queue depth of ``echo`` and ``hz``.
SUBSCRIPTION_DEPTH = 100
#: ``echo`` and ``hz`` say that a topic has no publisher yet after this long, s.
WARN_AFTER_S = 3.0
#: Every rclpy node publishes its log here (see :func:`nodes_without_endpoints`).
ROSOUT = "/rosout"


def _msg_type_or_exit(type_name: str):
    """``pkg/msg/Type`` -> the message class; exits with a message when it is not installed."""
    try:
        return topics.import_type(type_name)
    except ValueError as exc:
        raise SystemExit(f"lander-topic: {exc}") from exc


def _qos_like_publishers(node, topic: str):
    """A QoS matching every publisher of ``topic`` (see
    :func:`lander_msgs_py.topics.subscription_policy`): latched data arrives when every publisher
    is latched, and it is reliable when every publisher is."""
    offered = [i.qos_profile for i in node.get_publishers_info_by_topic(topic)]
    return topics.subscription_policy(offered).qos(SUBSCRIPTION_DEPTH)


def similar_topics(topic: str, known: list[str], limit: int = 3) -> list[str]:
    """The known topic names closest to a misspelled ``topic`` (closest first)."""
    by_name = difflib.get_close_matches(topic, known, n=limit, cutoff=0.5)
    # also the topics that share its last part (/lander/thrust_cmd for /thrust_cmd)
    leaf = topic.rstrip("/").rsplit("/", 1)[-1]
    by_leaf = [k for k in known if leaf and k.rsplit("/", 1)[-1] == leaf]
    return list(dict.fromkeys(by_leaf + by_name))[:limit]


def _wait_for_topic(node, executor, topic: str, timeout_s: float, warn_s: float) -> str | None:
    start = time.monotonic()
    warned = False
    while time.monotonic() - start < timeout_s:
        known = node.get_topic_names_and_types()
        for name, types in known:
            if name == topic and types and node.get_publishers_info_by_topic(topic):
                return types[0]
        if not warned and time.monotonic() - start >= warn_s:
            warned = True
            names = sorted(n for n, _ in known)
            close = similar_topics(topic, names)
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            print(
                f"lander-topic: no publisher on {topic} after {warn_s:g} s (still waiting, "
                f"up to {timeout_s:g} s){hint}",
                file=sys.stderr,
                flush=True,
            )
        executor.spin_once(timeout_sec=0.05)
    return None


def _subscribe(node, executor, args, callback, *, raw: bool = False) -> bool:
    """Subscribe ``callback`` to ``args.topic`` once a publisher shows up (False: none did)."""
    type_name = _wait_for_topic(node, executor, args.topic, args.timeout, WARN_AFTER_S)
    if type_name is None:
        print(
            f"lander-topic: no publisher on {args.topic} after {args.timeout:g} s", file=sys.stderr
        )
        return False
    node.create_subscription(
        _msg_type_or_exit(type_name),
        args.topic,
        callback,
        _qos_like_publishers(node, args.topic),
        raw=raw,
    )
    return True


def nodes_without_endpoints(node) -> list[str]:
    """Other nodes whose endpoints have not been discovered yet.

    A participant announces its nodes before discovery has matched their publishers and
    subscriptions; every rclpy node publishes ``/rosout``, so a node listed without it is one
    whose endpoints are still on their way.
    """
    own = node.get_fully_qualified_name()
    waiting = []
    for name, namespace in node.get_node_names_and_namespaces():
        full = f"{namespace.rstrip('/')}/{name}"
        if full == own:
            continue
        try:
            published = node.get_publisher_names_and_types_by_node(name, namespace)
        except Exception:  # noqa: BLE001 - the node left meanwhile
            continue
        if ROSOUT not in {topic for topic, _types in published}:
            waiting.append(full)
    return waiting


def cmd_list(node, executor, args) -> int:
    # Discovery has no end marker: gather until another node has shown up, every other node's
    # endpoints have arrived (:func:`nodes_without_endpoints`), and the list has then been
    # stable for a while (this node's own topics appear at once).
    start = time.monotonic()
    own = node.get_fully_qualified_name()
    seen, stable_since = None, start
    waiting: list[str] = []
    while time.monotonic() - start < args.timeout:
        executor.spin_once(timeout_sec=0.05)
        now = sorted(node.get_topic_names_and_types())
        if now != seen:
            seen, stable_since = now, time.monotonic()
            continue
        others = [
            n for n, ns in node.get_node_names_and_namespaces() if f"{ns.rstrip('/')}/{n}" != own
        ]
        waiting = nodes_without_endpoints(node)
        if others and not waiting and time.monotonic() - stable_since > args.settle:
            break
    else:
        if waiting:
            print(
                f"lander-topic: after {args.timeout:g} s the endpoints of {', '.join(waiting)} "
                "are still unknown; the list may be short",
                file=sys.stderr,
            )
    for name, types in seen or []:
        print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def cmd_echo(node, executor, args) -> int:
    remaining = 1 if args.once else args.count
    printed = 0

    def on_message(msg) -> None:
        nonlocal printed
        if remaining and printed >= remaining:
            return
        sys.stdout.write(message_to_yaml(msg, no_arr=args.no_arr, no_str=args.no_str))
        sys.stdout.write("---\n")
        sys.stdout.flush()
        printed += 1

    if not _subscribe(node, executor, args, on_message):
        return 1
    while not remaining or printed < remaining:
        executor.spin_once(timeout_sec=0.1)
    return 0


def cmd_hz(node, executor, args) -> int:
    stamps: list[float] = []

    def on_message(_msg) -> None:
        stamps.append(time.monotonic())

    if not _subscribe(node, executor, args, on_message, raw=True):
        return 1
    reports = 0
    next_report = time.monotonic() + 1.0
    reported_up_to = 0  # messages received at the last report
    while not args.count or reports < args.count:
        executor.spin_once(timeout_sec=0.05)
        if time.monotonic() < next_report:
            continue
        next_report += 1.0
        reports += 1
        if len(stamps) == reported_up_to:
            since = f" for {time.monotonic() - stamps[-1]:.1f} s" if stamps else ""
            print(f"no new messages{since}", flush=True)
            continue
        reported_up_to = len(stamps)
        window = stamps[-(args.window + 1) :]
        if len(window) < 3:
            print("too few messages for a rate yet", flush=True)
            continue
        gaps = [b - a for a, b in zip(window, window[1:], strict=False)]
        mean = statistics.fmean(gaps)
        std = statistics.pstdev(gaps)
        print(
            f"average rate: {1.0 / mean:.3f}\n\tmin: {min(gaps):.3f}s max: {max(gaps):.3f}s "
            f"std dev: {std:.5f}s window: {len(gaps)}",
            flush=True,
        )
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="lander-topic", description="List, echo and time ROS 2 topics without ros2cli."
    )
    sub = parser.add_subparsers(dest="command", required=True)
    p_list = sub.add_parser("list", help="list the topics of the graph")
    p_list.add_argument("-t", "--show-types", action="store_true", help="print the types too")
    p_list.add_argument("--timeout", type=float, default=5.0, help="longest discovery time, s")
    p_list.add_argument(
        "--settle",
        type=float,
        default=0.7,
        help="stop once the list has not changed for this long, s",
    )
    p_echo = sub.add_parser("echo", help="print messages as YAML")
    p_echo.add_argument("topic")
    p_echo.add_argument("--once", action="store_true", help="print one message and exit")
    p_echo.add_argument("-n", "--count", type=int, default=0, help="exit after N messages")
    p_echo.add_argument("--no-arr", action="store_true", help="do not print array contents")
    p_echo.add_argument("--no-str", action="store_true", help="do not print string contents")
    p_echo.add_argument(
        "--timeout",
        type=float,
        default=10.0,
        help=f"give up when no publisher appears within this time, s (a warning naming "
        f"similar topics after {WARN_AFTER_S:g} s)",
    )
    p_hz = sub.add_parser("hz", help="print the publishing rate once a second")
    p_hz.add_argument("topic")
    p_hz.add_argument("-w", "--window", type=int, default=100, help="messages in the window")
    p_hz.add_argument(
        "-n", "--count", type=int, default=0, help="exit after N reports (one a second)"
    )
    p_hz.add_argument("--timeout", type=float, default=10.0)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if getattr(args, "count", 0) < 0 or (
        hasattr(args, "timeout") and not math.isfinite(args.timeout)
    ):
        print("lander-topic: --count must be >= 0 and --timeout finite", file=sys.stderr)
        return 2
    handler = {"list": cmd_list, "echo": cmd_echo, "hz": cmd_hz}[args.command]

    def make_node():
        import rclpy

        return rclpy.create_node("lander_topic", start_parameter_services=False)

    return run_node(make_node, "lander-topic", body=lambda n, e: handler(n, e, args))


if __name__ == "__main__":
    sys.exit(main())
