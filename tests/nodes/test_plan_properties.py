"""Property-based: random PlanPath requests at the guidance service (in process, private context).

A request is a valid one with up to three fields changed to a random value (zero, negative,
NaN, infinite, huge, tiny, or the valid one scaled) and maybe a profile (a shipped name, a random
string, a file that no loader reads). Every request must be answered (within the guard
:data:`ANSWER_GUARD_S`; the planner's own time budget is 20 s), a refusal (``INVALID_REQUEST``)
must name a field, and after all of them the node still plans a good request. Derandomized and
bounded.
"""

from __future__ import annotations

import math

import pytest

pytest.importorskip("lander_msgs.srv", reason="lander_msgs not built")

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from lander_msgs.msg import GuidancePath  # noqa: E402
from lander_msgs.srv import PlanPath  # noqa: E402

from lander_guidance.guidance_node import GuidanceNode  # noqa: E402
from lander_msgs_py import topics  # noqa: E402
from tests.nodes.helpers import Graph  # noqa: E402

pytestmark = pytest.mark.node

#: Longest wait for one answer (a hang, not a slow answer: the planner stops itself at 20 s).
ANSWER_GUARD_S = 90.0

#: What a refusal of a request must name: one of the request's fields or the problem's keys.
FIELD_NAMES = (
    "profile", "vehicle.", "gravity_m_s2", "initial.", "target.", "constraints.",
    "discretisation.", "time_of_flight_s", "run_token", "request:",
)  # fmt: skip

#: The base request: the paper's vehicle given inline, the first input set of Table 2.
BASE = {
    "dry_mass_kg": 728.28,
    "wet_mass_kg": 2427.6,
    "thrust_min_n": 7282.8,
    "thrust_max_n": 24276.0,
    "alpha_kg_per_n_s": 0.0015,
    "max_propellant_fraction": 0.7,
    "glide_slope_deg": 0.0,
    "max_speed_m_s": 0.0,
    "max_descent_speed_m_s": 0.0,
    "max_vertical_accel_m_s2": 0.0,
    "max_thrust_tilt_deg": 0.0,
    "nodes_per_second": 15.0,
    "time_of_flight_s": 0.0,
}
VECTORS = {
    "gravity": (0.0, 0.0, -9.81),
    "initial_position": (40.0, 40.0, 60.0),
    "initial_velocity": (0.0, 0.0, 0.0),
    "target_position": (-40.0, -10.0, -1.18),
    "target_velocity": (0.0, 0.0, 0.0),
}

ODD = st.sampled_from(
    [0.0, -1.0, math.nan, math.inf, -math.inf, 1e300, -1e300, 1e-300, 5e-324, 1e9, 1e6]
)


FIELDS = [*BASE, *(f"{key}.{axis}" for key in VECTORS for axis in "xyz")]


def _odd_or_scaled(base: float):
    return st.one_of(
        ODD, st.floats(min_value=0.5, max_value=2.0).map(lambda f: base * f if base else f)
    )


@st.composite
def requests(draw, bad_profile: str):
    """The base request with up to three fields changed, and maybe another profile."""
    req = PlanPath.Request(**BASE)
    for key, base in VECTORS.items():
        vec = getattr(req, key)
        vec.x, vec.y, vec.z = base
    req.profile = draw(
        st.one_of(
            st.just(""),
            st.just(""),
            st.sampled_from(["paper", "gfoldlander", "no-such-profile", bad_profile, "/", "."]),
            st.text(max_size=40).filter(lambda t: "\0" not in t),
        )
    )
    for name in draw(st.lists(st.sampled_from(FIELDS), max_size=3, unique=True)):
        key, _, axis = name.partition(".")
        target = getattr(req, key) if axis else req
        attr = axis or key
        setattr(target, attr, float(draw(_odd_or_scaled(getattr(target, attr)))))
    return req


def _call(graph, client, req):
    future = client.call_async(req)
    assert graph.spin_until(future.done, ANSWER_GUARD_S), "no answer: the service hangs"
    return future.result()


def test_random_plan_requests_are_answered_and_refusals_name_their_field(tmp_path):
    bad_profile = tmp_path / "broken.yaml"
    bad_profile.write_bytes(b"body: \xff\n")
    graph = Graph()
    try:
        graph.add(GuidanceNode(context=graph.context))
        client = graph.node("peer").create_client(PlanPath, topics.PLAN_PATH.name)
        assert graph.spin_until(client.service_is_ready, 10.0)
        answered = {"refused": 0, "planned": 0, "other": 0}

        @settings(
            derandomize=True,
            max_examples=30,
            deadline=None,  # bounded by the answer guard, not by the machine's speed
            suppress_health_check=[HealthCheck.too_slow],
            database=None,
        )
        @given(requests(str(bad_profile)))
        def check(req):
            resp = _call(graph, client, req)
            assert resp.message, "an answer without a reason"
            if resp.status == GuidancePath.STATUS_INVALID_REQUEST:
                assert not resp.success
                assert any(name in resp.message for name in FIELD_NAMES), resp.message
                answered["refused"] += 1
            elif resp.success:
                answered["planned"] += 1
            else:
                answered["other"] += 1  # INFEASIBLE, ERROR (numerics): a reason, no path

        check()
        # the random requests reached both sides of validation
        assert answered["refused"] > 0 and answered["planned"] + answered["other"] > 0, answered
        good = PlanPath.Request(**BASE)
        for key, base in VECTORS.items():
            vec = getattr(good, key)
            vec.x, vec.y, vec.z = base
        resp = _call(graph, client, good)
        assert resp.success, resp.message
    finally:
        graph.close()
