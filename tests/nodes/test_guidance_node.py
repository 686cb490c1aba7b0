"""guidance_node serves paths, latches them, and answers bad requests with a reason."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("lander_msgs.srv", reason="lander_msgs not built")

from lander_msgs.msg import GuidancePath  # noqa: E402
from lander_msgs.srv import PlanPath  # noqa: E402

from lander_core import files  # noqa: E402
from lander_guidance.guidance_node import GuidanceNode  # noqa: E402
from lander_msgs_py import rosenv, topics  # noqa: E402
from lander_msgs_py.convert import msg_to_path  # noqa: E402
from tests.nodes.helpers import Graph  # noqa: E402

pytestmark = pytest.mark.node


@pytest.fixture
def graph():
    g = Graph()
    g.add(GuidanceNode(context=g.context))
    yield g
    g.close()


def _request(**overrides) -> PlanPath.Request:
    req = PlanPath.Request(profile="paper")
    req.initial_position.x, req.initial_position.y, req.initial_position.z = 40.0, 40.0, 60.0
    req.target_position.x, req.target_position.y, req.target_position.z = -40.0, -10.0, -1.18
    for key, value in overrides.items():
        setattr(req, key, value)
    return req


def _call(graph, client, req, timeout_s=30.0):
    assert graph.spin_until(client.service_is_ready, 10.0), "service never appeared"
    future = client.call_async(req)
    assert graph.spin_until(future.done, timeout_s), "no answer"
    return future.result()


def test_plan_is_served_and_latched(graph):
    peer = graph.node("peer")
    client = peer.create_client(PlanPath, topics.PLAN_PATH.name)
    resp = _call(graph, client, _request())
    assert resp.success, resp.message
    assert resp.status == GuidancePath.STATUS_OPTIMAL
    path = msg_to_path(resp.path)
    np.testing.assert_allclose(path.pos_world_m[0], [40.0, 40.0, 60.0], atol=1e-6)
    np.testing.assert_allclose(path.pos_world_m[-1], [-40.0, -10.0, -1.18], atol=1e-4)
    np.testing.assert_allclose(path.vel_world_m_s[[0, -1]], 0.0, atol=1e-4)
    assert path.mass_kg[0] == pytest.approx(2427.6)
    assert resp.path.fuel_kg == pytest.approx(path.mass_kg[0] - path.mass_kg[-1], rel=1e-6)
    assert resp.lossless_gap < 1e-4 and resp.n_solves >= 1 and resp.solver
    # A late subscriber still receives the latched path.
    received = []
    peer.create_subscription(GuidancePath, topics.PATH.name, received.append, topics.PATH.qos())
    assert graph.spin_until(lambda: received, 10.0)
    assert received[0].t_f_s == pytest.approx(resp.path.t_f_s)


@pytest.mark.parametrize(
    ("overrides", "needle"),
    [
        (
            {
                "profile": "",
                "dry_mass_kg": -1.0,
                "wet_mass_kg": 100.0,
                "thrust_min_n": 1.0,
                "thrust_max_n": 2.0,
                "alpha_kg_per_n_s": 1e-3,
            },
            "dry_mass",
        ),
        (
            {
                "profile": "",
                "dry_mass_kg": 700.0,
                "wet_mass_kg": 2400.0,
                "thrust_min_n": 3e4,
                "thrust_max_n": 2e4,
                "alpha_kg_per_n_s": 1e-3,
            },
            "thrust_min",
        ),
        ({"profile": "no-such-profile"}, "profile"),
        ({"max_speed_m_s": math.nan}, "max_speed"),
    ],
)
def test_bad_request_answers_false_with_a_reason_and_keeps_serving(graph, overrides, needle):
    peer = graph.node("peer")
    client = peer.create_client(PlanPath, topics.PLAN_PATH.name)
    bad = _call(graph, client, _request(**overrides))
    assert not bad.success
    assert bad.status == GuidancePath.STATUS_INVALID_REQUEST
    assert needle in bad.message
    good = _call(graph, client, _request())
    assert good.success


@pytest.fixture
def bad_profiles(tmp_path):
    """Profile files no loader can read, by what is wrong with them."""
    good = (files.CONFIG_DIR / "profiles" / "paper.yaml").read_text()
    cases = {
        "non-utf8": b"name: \xff\xfe\n",
        "a list": b"[1, 2]\n",
        "body a list": good.replace("body:\n", "body: [1]\nx_body:\n", 1).encode(),
        "too large": good.encode() + b"#" * files.MAX_FILE_BYTES,
        "alias bomb": (
            b"a0: &a0 [x, x, x, x, x, x, x, x, x]\n"
            + b"".join(
                f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 9)}]\n".encode() for i in range(1, 9)
            )
            + b"name: *a8\n"
        ),
        "deep": b"name: " + b"[" * 500 + b"]" * 500 + b"\n",
        "nul": b"name: \x00\n",
    }
    out = {}
    for label, content in cases.items():
        path = tmp_path / f"{label.replace(' ', '_')}.yaml"
        path.write_bytes(content)
        out[label] = str(path)
    out["a folder"] = str(tmp_path)
    out["a name too long"] = "p" * 5000  # (a NUL cannot travel: a ROS string ends at it)
    return out


def test_a_profile_file_no_loader_can_read_is_refused_and_the_node_keeps_serving(
    graph, bad_profiles
):
    peer = graph.node("peer")
    client = peer.create_client(PlanPath, topics.PLAN_PATH.name)
    for label, path in bad_profiles.items():
        bad = _call(graph, client, _request(profile=path))
        assert not bad.success, label
        assert bad.status == GuidancePath.STATUS_INVALID_REQUEST, label
        assert bad.message.startswith("profile: "), (label, bad.message)
        assert len(bad.message) < 1500, (label, len(bad.message))
    good = _call(graph, client, _request())
    assert good.success, good.message


@pytest.mark.parametrize(
    ("overrides", "needle"),
    [
        ({"nodes_per_second": 1.0e6}, "discretisation.nodes_per_second: must be in (0, 100]"),
        ({"time_of_flight_s": 1.0e7}, "time_of_flight_s: must be in (0, 600]"),
        ({"time_of_flight_s": 20.0, "nodes_per_second": 60.0}, "needs more than the limit"),
        ({"nodes_per_second": 99.0}, "needs more than the limit of 1000 nodes"),
    ],
)
def test_requests_beyond_the_resource_limits_are_refused_before_a_big_solve(
    graph, overrides, needle
):
    peer = graph.node("peer")
    client = peer.create_client(PlanPath, topics.PLAN_PATH.name)
    bad = _call(graph, client, _request(**overrides))
    assert not bad.success and bad.status == GuidancePath.STATUS_INVALID_REQUEST
    assert needle in bad.message
    # nothing beyond the search's own 40-node probes was ever solved
    assert bad.n_solves == 0 or "needs more than the limit" in bad.message
    assert _call(graph, client, _request()).success


def test_upward_gravity_in_a_request_is_refused(graph):
    peer = graph.node("peer")
    client = peer.create_client(PlanPath, topics.PLAN_PATH.name)
    req = _request(
        profile="", dry_mass_kg=728.28, wet_mass_kg=2427.6, thrust_min_n=7282.8,
        thrust_max_n=24276.0, alpha_kg_per_n_s=0.0015,
    )  # fmt: skip
    req.gravity.z = 9.81
    bad = _call(graph, client, req)
    assert not bad.success and bad.status == GuidancePath.STATUS_INVALID_REQUEST
    assert bad.message.startswith("gravity_m_s2: must point down")
    req.gravity.z = -9.81
    assert _call(graph, client, req).success


def test_a_node_with_a_run_token_serves_only_requests_that_carry_it():
    from rclpy.parameter import Parameter

    g = Graph()
    try:
        token = Parameter(rosenv.RUN_TOKEN_PARAMETER, value="run-a-token")
        g.add(GuidanceNode(context=g.context, parameter_overrides=[token]))
        peer = g.node("stray")
        client = peer.create_client(PlanPath, topics.PLAN_PATH.name)
        for given, why in (("", "missing"), ("run-b-token", "not this run's token")):
            refused = _call(g, client, _request(run_token=given))
            assert not refused.success and refused.status == GuidancePath.STATUS_INVALID_REQUEST
            assert refused.message.startswith(f"run_token: {why}")
            assert refused.n_solves == 0
        served = _call(g, client, _request(run_token="run-a-token"))
        assert served.success, served.message
    finally:
        g.close()


def test_a_node_without_a_token_serves_every_request(graph):
    peer = graph.node("peer")
    client = peer.create_client(PlanPath, topics.PLAN_PATH.name)
    assert _call(graph, client, _request(run_token="anything")).success
