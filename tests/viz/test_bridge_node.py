"""The bridge in-process: fed the lander's own messages, it publishes the standard ones with
the values of :mod:`lander_viz.scene`; and a recording of them opens with rosbags and
mcap-ros2-support from the schemas the recorder embeds."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

pytestmark = pytest.mark.node

STANDARD_TYPES = (
    "nav_msgs/msg/Odometry",
    "nav_msgs/msg/Path",
    "geometry_msgs/msg/TransformStamped",
    "geometry_msgs/msg/WrenchStamped",
    "visualization_msgs/msg/MarkerArray",
    "lander_msgs/msg/TrackingError",
)


def _path_msg():
    from lander_core.types import GuidancePath
    from lander_msgs_py.convert import path_to_msg

    path = GuidancePath(
        t_s=np.array([0.0, 5.0, 10.0]),
        pos_world_m=np.array([[40.0, 80.0, 100.0], [20.0, 40.0, 50.0], [0.0, 0.0, 0.0]]),
        vel_world_m_s=np.array([[0.0, 0.0, -10.0]] * 3),
        accel_thrust_m_s2=np.zeros((3, 3)),
        mass_kg=np.array([2375.0, 2200.0, 2000.0]),
        sigma_m_s2=np.zeros(3),
    )
    return path, path_to_msg(path)


def test_the_bridge_turns_lander_messages_into_standard_ones():
    from geometry_msgs.msg import TransformStamped
    from lander_msgs.msg import AppliedThrust, TrackingError
    from nav_msgs.msg import Odometry, Path
    from visualization_msgs.msg import Marker, MarkerArray

    from lander_core.types import FlightPhase, VehicleState
    from lander_msgs_py import topics
    from lander_msgs_py.convert import state_to_msg, wrench_to_msg
    from lander_viz import BRIDGE_INPUTS
    from lander_viz.bridge_node import BridgeNode
    from lander_viz.scene import body_pose
    from tests.nodes.helpers import Graph, collect

    graph = Graph()
    try:
        graph.add(BridgeNode(context=graph.context))
        peer = graph.node("fake_sim")
        got = {
            "odom": collect(peer, Odometry, topics.ODOMETRY.name),
            "tf": collect(peer, TransformStamped, topics.BODY_TRANSFORM.name),
            "path": collect(peer, Path, topics.NAV_PATH.name, topics.NAV_PATH.qos()),
            "vehicle": collect(
                peer, MarkerArray, topics.VEHICLE_MARKERS.name, topics.VEHICLE_MARKERS.qos()
            ),
            "forces": collect(peer, MarkerArray, topics.FORCE_MARKERS.name),
            "tracking": collect(peer, TrackingError, topics.TRACKING.name),
        }
        pubs = {t.name: topics.publisher(peer, t) for t in BRIDGE_INPUTS}
        assert graph.spin_until(
            lambda: all(p.get_subscription_count() > 0 for p in pubs.values())
        ), "the bridge never subscribed to its inputs"
        path, path_msg = _path_msg()
        pubs[topics.PATH.name].publish(path_msg)
        assert graph.spin_until(lambda: got["path"] and len(got["vehicle"]) >= 1)
        assert graph.spin_until(lambda: any(len(m.markers) for m in got["vehicle"]))

        # on the path at t = 5 s, tilted a little, centre of mass 0.35 m below O_b
        q = np.array([0.0, np.sin(0.05), 0.0, np.cos(0.05)])
        state = VehicleState(
            t_s=5.0, tick=300, pos_world_m=np.array([20.0, 40.0, 50.0]),
            vel_world_m_s=np.array([0.0, 0.0, -10.0]), q_world_body=q,
            omega_world_rad_s=np.array([0.0, 0.1, 0.0]), mass_kg=2200.0,
            com_body_m=np.array([0.0, 0.0, -0.35]), phase=FlightPhase.FLYING,
        )  # fmt: skip
        state_msg = state_to_msg(state, episode=1)
        applied = AppliedThrust()
        applied.upper_n = np.array([1000.0, 0.0, 0.0, 0.0])
        applied.lower_n = np.array([5000.0, 5000.0, 5000.0, 5000.0])
        pubs[topics.APPLIED.name].publish(applied)
        assert graph.spin_until(lambda: got["forces"])
        pubs[topics.STATE.name].publish(state_msg)
        assert graph.spin_until(lambda: got["odom"] and got["tf"] and got["tracking"])
        stamp = state_msg.header.stamp
        pubs[topics.WRENCH.name].publish(
            wrench_to_msg(np.array([0.0, 0.0, 20000.0]), np.zeros(3), stamp=stamp)
        )
        assert graph.spin_until(lambda: len(got["forces"]) >= 2)
    finally:
        graph.close()

    pose = body_pose(state)
    odom, tf = got["odom"][-1], got["tf"][-1]
    assert (odom.header.frame_id, odom.child_frame_id) == ("world", "body")
    p = odom.pose.pose.position
    assert_allclose([p.x, p.y, p.z], pose.origin_world_m)
    t = odom.twist.twist
    assert_allclose([t.linear.x, t.linear.y, t.linear.z], pose.vel_body_m_s)
    assert_allclose([t.angular.x, t.angular.y, t.angular.z], pose.omega_body_rad_s)
    tr = tf.transform.translation
    assert_allclose([tr.x, tr.y, tr.z], pose.origin_world_m)
    assert (tf.header.frame_id, tf.child_frame_id) == ("world", "body")

    nav = got["path"][-1]
    assert_allclose(
        [[s.pose.position.x, s.pose.position.y, s.pose.position.z] for s in nav.poses],
        path.pos_world_m,
    )

    vehicle = got["vehicle"][-1]
    spaces = [m.ns for m in vehicle.markers]
    assert spaces.count("legs") == 4 and spaces.count("feet") == 4
    assert spaces.count("body") == 1 and spaces.count("pad") == 1
    pad = next(m for m in vehicle.markers if m.ns == "pad")
    assert pad.header.frame_id == "world" and not pad.frame_locked
    assert (pad.pose.position.x, pad.pose.position.y) == (0.0, 0.0)  # under the path's end
    assert all(m.frame_locked for m in vehicle.markers if m.ns != "pad")

    thrust = got["forces"][0]
    assert [m.ns for m in thrust.markers] == ["thrust"] * 8
    actions = [m.action for m in thrust.markers]
    assert actions == [Marker.ADD, Marker.DELETE, Marker.DELETE, Marker.DELETE] + [Marker.ADD] * 4
    wrench = got["forces"][-1]
    assert [(m.ns, m.id) for m in wrench.markers] == [("wrench", 0), ("wrench", 1)]
    assert wrench.markers[1].action == Marker.DELETE  # zero torque: no arrow

    tracking = got["tracking"][-1]
    assert tracking.position_error_norm_m == pytest.approx(0.0, abs=1e-9)
    assert tracking.attitude_error_deg == pytest.approx(np.degrees(0.1), rel=1e-6)
    assert tracking.thrust_total_n == pytest.approx(21000.0)
    assert (tracking.episode, tracking.tick) == (1, 300)


def test_a_recording_of_the_standard_types_opens_with_rosbags_and_mcap_ros2(tmp_path):
    from geometry_msgs.msg import TransformStamped, WrenchStamped
    from lander_msgs.msg import TrackingError
    from nav_msgs.msg import Odometry, Path
    from rclpy.serialization import serialize_message
    from visualization_msgs.msg import Marker, MarkerArray

    from lander_analysis.mcap_record import SCHEMA_SEPARATOR, McapRecordWriter, schema_text

    odom = Odometry(child_frame_id="body")
    odom.header.frame_id = "world"
    odom.pose.pose.position.z = 42.0
    markers = MarkerArray(markers=[Marker(ns="thrust", id=3, type=Marker.ARROW)])
    markers.markers[0].points = [odom.pose.pose.position]
    tracking = TrackingError(attitude_error_deg=7.5)
    samples = {
        "/odom": odom,
        "/path": Path(),
        "/tf": TransformStamped(child_frame_id="body"),
        "/wrench": WrenchStamped(),
        "/markers": markers,
        "/tracking": tracking,
    }
    record = tmp_path / "standard.mcap"
    with McapRecordWriter(record) as writer:
        for i, (topic, msg) in enumerate(samples.items()):
            type_name = f"{type(msg).__module__.split('.')[0]}/msg/{type(msg).__name__}"
            assert type_name == STANDARD_TYPES[i]
            writer.add_channel(topic, type_name)
            writer.write(topic, serialize_message(msg), 1_000 + i)

    # every nested type's definition is in the schema, after its separator line
    text = schema_text("visualization_msgs/msg/MarkerArray")
    for nested in ("visualization_msgs/msg/Marker", "std_msgs/msg/Header", "geometry_msgs/msg/Pose",
                   "std_msgs/msg/ColorRGBA", "builtin_interfaces/msg/Duration"):  # fmt: skip
        assert f"{SCHEMA_SEPARATOR}\nMSG: {nested}\n" in text, nested

    from mcap_ros2.reader import read_ros2_messages

    decoded = {m.channel.topic: m.ros_msg for m in read_ros2_messages(str(record))}
    assert decoded["/odom"].pose.pose.position.z == 42.0
    assert decoded["/odom"].child_frame_id == "body"
    assert decoded["/markers"].markers[0].points[0].z == 42.0
    assert decoded["/tracking"].attitude_error_deg == 7.5

    from rosbags.highlevel import AnyReader

    with AnyReader([record]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        assert sorted(types.values()) == sorted(STANDARD_TYPES)
        seen = {}
        for connection, _t, raw in reader.messages():
            seen[connection.topic] = reader.deserialize(raw, connection.msgtype)
    assert seen["/odom"].pose.pose.position.z == 42.0
    assert seen["/markers"].markers[0].ns == "thrust"
    assert seen["/tracking"].attitude_error_deg == 7.5
