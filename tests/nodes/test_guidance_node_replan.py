"""guidance_node serves re-plans: two clients with overlapping requests, answered in order, each
path numbered, a bad state refused with its reason while the service keeps serving."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("lander_msgs.srv", reason="lander_msgs not built")

from lander_msgs.msg import GuidancePath  # noqa: E402
from lander_msgs.srv import PlanPath  # noqa: E402

from lander_guidance.guidance_node import GuidanceNode  # noqa: E402
from lander_msgs_py import topics  # noqa: E402
from lander_msgs_py.convert import msg_to_path  # noqa: E402
from tests.nodes.helpers import Graph, collect  # noqa: E402

pytestmark = pytest.mark.node


@pytest.fixture
def graph():
    g = Graph()
    g.add(GuidanceNode(context=g.context))
    yield g
    g.close()


def release(episode: int) -> PlanPath.Request:
    req = PlanPath.Request(profile="paper", prepare_replan=True, episode=episode)
    req.initial_position.x, req.initial_position.y, req.initial_position.z = 40.0, 40.0, 60.0
    req.target_position.x, req.target_position.y, req.target_position.z = -40.0, -10.0, -1.18
    return req


def replan_from(path, t_s: float, episode: int, *, mass_kg: float | None = None):
    """A re-plan from the node of ``path`` nearest ``t_s``, 0.3 m off it."""
    k = int(np.argmin(np.abs(path.t_s - t_s)))
    req = release(episode)
    req.prepare_replan, req.replan = False, True
    pos = path.pos_world_m[k] + np.array([0.3, 0.0, 0.0])
    req.initial_position.x, req.initial_position.y, req.initial_position.z = pos.tolist()
    v = path.vel_world_m_s[k]
    req.initial_velocity.x, req.initial_velocity.y, req.initial_velocity.z = v.tolist()
    req.initial_mass_kg = float(path.mass_kg[k]) if mass_kg is None else mass_kg
    req.time_to_go_s = float(path.t_f_s - path.t_s[k])
    req.start_time_s = float(path.t_s[k])
    return req


def test_two_clients_overlapping_replans_are_answered_in_order(graph):
    a = graph.node("client_a").create_client(PlanPath, topics.PLAN_PATH.name)
    b = graph.node("client_b").create_client(PlanPath, topics.PLAN_PATH.name)
    watcher = graph.node("watcher")
    # deep enough to keep every path published while the executor serves the requests
    deep = topics.QosPolicy(reliable=True, latched=True).qos(100)
    latched = collect(watcher, GuidancePath, topics.PATH.name, deep)
    assert graph.spin_until(lambda: a.service_is_ready() and b.service_is_ready(), 10.0)
    first = [a.call_async(release(1)), b.call_async(release(7))]
    assert graph.spin_until(lambda: all(f.done() for f in first), 120.0), "no release plans"
    plan_a, plan_b = (f.result() for f in first)
    assert plan_a.success and plan_b.success, (plan_a.message, plan_b.message)
    assert (plan_a.path.path_id, plan_b.path.path_id) == (1, 2)  # in the order sent
    path = msg_to_path(plan_a.path)
    # five requests at once, from both clients, one with a state the vehicle cannot be in
    sent = [
        (a, replan_from(path, 2.0, 1)),
        (b, replan_from(path, 2.5, 7)),
        (a, replan_from(path, 3.0, 1, mass_kg=math.nan)),
        (b, replan_from(path, 3.5, 7)),
        (a, replan_from(path, 4.0, 1)),
    ]
    futures = [client.call_async(req) for client, req in sent]
    assert graph.spin_until(lambda: all(f.done() for f in futures), 60.0), "re-plans unanswered"
    answers = [f.result() for f in futures]
    bad = answers[2]
    assert not bad.success and bad.status == GuidancePath.STATUS_INVALID_REQUEST
    assert "state.mass_kg" in bad.message
    # the re-planner's search has a wall-clock budget (0.2 s): on a loaded machine a re-plan
    # may fail by it, with that reason; the others are numbered in the order they were sent
    pairs = zip(sent, answers, strict=True)
    others = [(req, r) for i, ((_c, req), r) in enumerate(pairs) if i != 2]
    good = [(req, r) for req, r in others if r.success]
    assert all("time budget" in r.message for _req, r in others if not r.success)
    assert len(good) >= 2, [r.message for _req, r in others]
    ids = [r.path.path_id for _req, r in good]
    assert ids == list(range(3, 3 + len(good)))  # served one at a time, in order
    for req, r in good:
        assert r.path.replan and r.path.episode == req.episode
        assert r.path.start_time_s == pytest.approx(req.start_time_s)
        assert r.cpu_time_s > 0.0 and r.path.cpu_time_s == pytest.approx(r.cpu_time_s)
        planned = msg_to_path(r.path)
        start = [req.initial_position.x, req.initial_position.y, req.initial_position.z]
        np.testing.assert_allclose(planned.pos_world_m[0], start, atol=1e-6)
        np.testing.assert_allclose(planned.pos_world_m[-1], [-40.0, -10.0, -1.18], atol=1e-3)
        assert planned.mass_kg[0] == pytest.approx(req.initial_mass_kg)
    # every path served is on the latched topic, the refused one not
    assert graph.spin_until(lambda: len(latched) >= 2 + len(good), 10.0)
    assert [m.path_id for m in latched] == [1, 2, *ids]
