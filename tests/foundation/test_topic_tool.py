"""``lander-topic`` as a new user meets it: a misspelled topic gets a warning naming the close
ones, and ``hz`` says when messages stop coming instead of repeating the last rate."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from lander_msgs_py.topic_cli import similar_topics

KNOWN = ["/lander/state", "/lander/thrust_cmd", "/lander/thrust_applied", "/rosout"]


@pytest.mark.pure
@pytest.mark.parametrize(
    ("typed", "first"),
    [("/lander/thrust_cm", "/lander/thrust_cmd"), ("/thrust_cmd", "/lander/thrust_cmd"),
     ("/lander/stat", "/lander/state")],
)  # fmt: skip
def test_similar_topics_puts_the_intended_one_first(typed, first):
    assert similar_topics(typed, KNOWN)[0] == first


@pytest.mark.pure
def test_similar_topics_names_nothing_for_a_name_unlike_any():
    assert similar_topics("/quux", KNOWN) == []


#: Publishes ``/lander/thrust_cmd`` at 20 Hz for ``SECONDS`` then keeps its node alive, silent.
PUBLISHER = textwrap.dedent(
    """
    import sys, time, rclpy
    from lander_msgs_py import topics
    from lander_msgs.msg import ThrustCommand
    rclpy.init()
    node = rclpy.create_node("fake_controller")
    pub = topics.publisher(node, topics.COMMAND)
    seconds = float(sys.argv[1])
    start = time.monotonic()
    while time.monotonic() - start < 60:
        if time.monotonic() - start < seconds:
            pub.publish(ThrustCommand())
        rclpy.spin_once(node, timeout_sec=0.05)
    """
)


def _publisher(env, seconds: float) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", PUBLISHER, str(seconds)], env=env)


@pytest.mark.graph
def test_echo_of_a_misspelled_topic_warns_and_names_the_close_ones(child_env):
    proc = _publisher(child_env, 60)
    try:
        echo = subprocess.run(
            [sys.executable, "-m", "lander_msgs_py", "echo", "/lander/thrust_cm", "--timeout", "8"],
            env=child_env,
            capture_output=True,
            text=True,
            timeout=60,
        )
    finally:
        proc.kill()
        proc.wait()
    assert echo.returncode == 1
    assert "no publisher on /lander/thrust_cm after 3 s" in echo.stderr
    assert "did you mean /lander/thrust_cmd" in echo.stderr
    assert echo.stdout == ""


@pytest.mark.graph
def test_hz_says_no_new_messages_once_the_publisher_stops(child_env):
    proc = _publisher(child_env, 4.0)
    try:
        hz = subprocess.run(
            [sys.executable, "-m", "lander_msgs_py", "hz", "/lander/thrust_cmd", "-n", "9"],
            env=child_env,
            capture_output=True,
            text=True,
            timeout=90,
        )
    finally:
        proc.kill()
        proc.wait()
    assert hz.returncode == 0, hz.stderr
    reports = [line for line in hz.stdout.splitlines() if not line.startswith("\t")]
    assert len(reports) == 9, hz.stdout
    rates = [i for i, line in enumerate(reports) if line.startswith("average rate")]
    silent = [i for i, line in enumerate(reports) if line.startswith("no new messages for")]
    assert rates and silent, hz.stdout
    # once messages stopped, no rate is printed again
    assert max(rates) < min(silent) and silent == list(range(min(silent), 9)), hz.stdout
