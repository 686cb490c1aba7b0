"""The graph's names in one place: every type resolves, and the QoS rules for tools that adapt to
what publishers offer match every publisher (a subscription that asks for more loses one)."""

from __future__ import annotations

import subprocess
import sys
import time
from types import SimpleNamespace

import pytest

from lander_msgs_py import topics

pytest.importorskip("lander_msgs.msg", reason="lander_msgs not built")


def _offer(reliability: str, durability: str) -> SimpleNamespace:
    return SimpleNamespace(reliability=reliability, durability=durability)


@pytest.mark.pure
def test_every_topic_and_service_type_resolves_to_its_class():
    for topic in topics.ALL_TOPICS:
        cls = topic.msg_type()
        assert cls.__name__ == topic.type_name.split("/")[-1]
        assert cls.__module__.startswith(topic.type_name.split("/")[0] + ".msg")
    for service in (topics.PLAN_PATH, topics.RESET):
        cls = service.srv_type()
        assert cls.__name__ == service.type_name.split("/")[-1]
        assert hasattr(cls, "Request") and hasattr(cls, "Response")
    # the lander's six, the wrench, the bridge's six standard-message topics, /clock
    assert len({t.name for t in topics.ALL_TOPICS}) == len(topics.ALL_TOPICS) == 14
    assert topics.CLOCK not in topics.LANDER_TOPICS
    assert not set(topics.VIEW_TOPICS) & set(topics.LANDER_TOPICS)


@pytest.mark.pure
def test_names_and_decoding_import_neither_rclpy_nor_the_interfaces():
    probe = (
        "import sys, lander_msgs_py.topics, lander_msgs_py.decode, lander_analysis.recording; "
        "print(sorted(m for m in ('rclpy', 'lander_msgs') if m in sys.modules))"
    )
    done = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, timeout=60, check=False
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


@pytest.mark.pure
def test_latched_topics_keep_one_message_and_streams_ten():
    assert [t.name for t in topics.ALL_TOPICS if t.latched] == [
        topics.PATH.name,
        topics.STATUS.name,
        topics.NAV_PATH.name,
        topics.VEHICLE_MARKERS.name,
    ]
    for topic in topics.ALL_TOPICS:
        qos = topic.qos()
        assert qos.depth == (1 if topic.latched else 10)
        assert qos.reliability.name == "RELIABLE"
        assert qos.durability.name == ("TRANSIENT_LOCAL" if topic.latched else "VOLATILE")


@pytest.mark.pure
@pytest.mark.parametrize(
    "bad", ["LanderState", "lander_msgs/LanderState", "lander_msgs/msg/NoSuchType", "x/msg/Y"]
)
def test_a_bad_type_name_is_refused_naming_it(bad):
    with pytest.raises(ValueError, match=bad):
        topics.import_type(bad)


@pytest.mark.pure
@pytest.mark.parametrize(
    ("offered", "reliable", "latched"),
    [
        ([], True, False),
        ([_offer("reliable", "transient_local")], True, True),
        ([_offer("reliable", "transient_local")] * 2, True, True),
        # one volatile publisher: a transient-local request would not match it
        ([_offer("reliable", "transient_local"), _offer("reliable", "volatile")], True, False),
        # one best-effort publisher: a reliable request would not match it
        ([_offer("reliable", "volatile"), _offer("best_effort", "volatile")], False, False),
    ],
)
def test_a_subscription_asks_for_no_more_than_every_publisher_offers(offered, reliable, latched):
    assert topics.subscription_policy(offered) == topics.QosPolicy(reliable, latched)


@pytest.mark.pure
@pytest.mark.parametrize(
    ("offered", "reliable", "latched"),
    [
        ([], True, False),
        ([_offer("reliable", "transient_local"), _offer("reliable", "volatile")], True, True),
        ([_offer("best_effort", "volatile"), _offer("reliable", "volatile")], True, False),
        ([_offer("best_effort", "volatile")] * 2, False, False),
    ],
)
def test_a_replay_offers_the_most_any_recorded_publisher_offered(offered, reliable, latched):
    assert topics.publisher_policy(offered) == topics.QosPolicy(reliable, latched)


@pytest.mark.node
def test_the_subscription_rule_hears_a_latched_and_a_volatile_publisher(tmp_path):
    """Two publishers on one topic, one latched and one not: the rule's subscription receives
    both; one that insists on transient-local (what "latched if any publisher is" asks for) is
    incompatible with the volatile publisher and never hears it."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import String

    ctx = Context()
    rclpy.init(context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    nodes = [rclpy.create_node(n, context=ctx) for n in ("latched_pub", "plain_pub", "listener")]
    for node in nodes:
        executor.add_node(node)
    latched_pub, plain_pub, listener = nodes
    name = "/lander_test/mixed"
    try:
        pub_latched = latched_pub.create_publisher(
            String, name, topics.QosPolicy(latched=True).qos(1)
        )
        pub_plain = plain_pub.create_publisher(String, name, topics.QosPolicy().qos(10))
        pub_latched.publish(String(data="before"))
        deadline = time.monotonic() + 10.0
        while len(listener.get_publishers_info_by_topic(name)) < 2:
            assert time.monotonic() < deadline, "publishers never discovered"
            executor.spin_once(timeout_sec=0.02)
        offered = [i.qos_profile for i in listener.get_publishers_info_by_topic(name)]
        assert topics.subscription_policy(offered) == topics.QosPolicy(True, False)
        heard: list[str] = []
        insisting: list[str] = []
        listener.create_subscription(
            String,
            name,
            lambda m: heard.append(m.data),
            topics.subscription_policy(offered).qos(10),
        )
        listener.create_subscription(
            String, name, lambda m: insisting.append(m.data), topics.QosPolicy(latched=True).qos(10)
        )
        deadline = time.monotonic() + 10.0
        while pub_latched.get_subscription_count() < 2 or pub_plain.get_subscription_count() < 1:
            assert time.monotonic() < deadline, "subscriptions never matched"
            executor.spin_once(timeout_sec=0.02)
        deadline = time.monotonic() + 10.0
        while not ("latched" in heard and "plain" in heard and insisting):
            assert time.monotonic() < deadline, f"heard {heard}, insisting {insisting}"
            pub_latched.publish(String(data="latched"))
            pub_plain.publish(String(data="plain"))
            executor.spin_once(timeout_sec=0.05)
        # the insisting subscription matched the latched publisher only
        assert pub_latched.get_subscription_count() == 2
        assert pub_plain.get_subscription_count() == 1
        assert "plain" not in insisting
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=ctx)
