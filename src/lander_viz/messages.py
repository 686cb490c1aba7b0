"""The scene of :mod:`lander_viz.scene` as standard ROS messages (message classes, no rclpy).

- ``nav_msgs/Odometry``: frame ``world``, child frame ``body``; the pose is the body frame's
  (origin O_b), the twist is in body axes (the child frame), as REP 105 and the message's own
  comment want. Covariances are zero: the simulator's state is exact.
- ``geometry_msgs/TransformStamped``: world -> body, the same pose.
- ``nav_msgs/Path``: the guidance path's centre-of-mass nodes, upright orientation.
- ``visualization_msgs/MarkerArray``: the vehicle (namespaces ``body``, ``legs``, ``feet``:
  in the body frame, ``frame_locked`` so a viewer moves them with the transform; ``pad``: in the
  world frame), and the forces (``thrust``: eight arrows, ``wrench``: the desired force and
  torque). An arrow of zero length is sent as a DELETE of its marker.
"""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, PoseStamped, TransformStamped
from lander_msgs.msg import TrackingError
from nav_msgs.msg import Odometry, Path
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from lander_core.types import GuidancePath
from lander_msgs_py.convert import BODY_FRAME, WORLD_FRAME
from lander_viz.scene import Arrow, BodyPose, Tracking, VehicleScene

#: Colours (r, g, b); the body's opacity is ``ViewConfig.body_alpha``.
BODY_RGB = (0.85, 0.85, 0.88)
LEG_RGB = (0.25, 0.25, 0.3)
PAD_RGB = (0.9, 0.45, 0.1)
UPPER_THRUST_RGB = (1.0, 0.55, 0.0)
LOWER_THRUST_RGB = (1.0, 0.15, 0.05)
FORCE_RGB = (0.1, 0.45, 1.0)
TORQUE_RGB = (0.6, 0.2, 0.9)
#: Arrow head diameter and length, in shaft diameters.
HEAD_DIAMETER = 2.0
HEAD_LENGTH = 3.0
#: Arrows shorter than this are not drawn (a DELETE of their marker), m.
MIN_ARROW_M = 1e-3


def _xyz(msg, values) -> None:
    msg.x, msg.y, msg.z = (float(v) for v in values)


def _quat(msg, q) -> None:
    msg.x, msg.y, msg.z, msg.w = (float(v) for v in q)


def _color(rgb, alpha: float = 1.0) -> ColorRGBA:
    return ColorRGBA(r=float(rgb[0]), g=float(rgb[1]), b=float(rgb[2]), a=float(alpha))


def _point(values) -> Point:
    return Point(x=float(values[0]), y=float(values[1]), z=float(values[2]))


# --- odometry and transform --------------------------------------------------------------------


def odometry_msg(pose: BodyPose, stamp: Time) -> Odometry:
    msg = Odometry()
    msg.header.stamp = stamp
    msg.header.frame_id = WORLD_FRAME
    msg.child_frame_id = BODY_FRAME
    _xyz(msg.pose.pose.position, pose.origin_world_m)
    _quat(msg.pose.pose.orientation, pose.q_world_body)
    _xyz(msg.twist.twist.linear, pose.vel_body_m_s)
    _xyz(msg.twist.twist.angular, pose.omega_body_rad_s)
    return msg


def transform_msg(pose: BodyPose, stamp: Time) -> TransformStamped:
    msg = TransformStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = WORLD_FRAME
    msg.child_frame_id = BODY_FRAME
    _xyz(msg.transform.translation, pose.origin_world_m)
    _quat(msg.transform.rotation, pose.q_world_body)
    return msg


# --- path ---------------------------------------------------------------------------------------


def nav_path_msg(path: GuidancePath | None, stamp: Time) -> Path:
    """The path's nodes as poses (upright: the controller's attitude reference); no pose at all
    when there is no path in force."""
    msg = Path()
    msg.header.stamp = stamp
    msg.header.frame_id = WORLD_FRAME
    for position in () if path is None else path.pos_world_m:
        pose = PoseStamped()
        pose.header = msg.header
        _xyz(pose.pose.position, position)
        pose.pose.orientation.w = 1.0
        msg.poses.append(pose)
    return msg


# --- markers ------------------------------------------------------------------------------------


def _marker(ns: str, marker_id: int, kind: int, frame: str, stamp: Time) -> Marker:
    m = Marker()
    m.header.stamp = stamp
    m.header.frame_id = frame
    m.ns, m.id, m.type, m.action = ns, marker_id, kind, Marker.ADD
    m.pose.orientation.w = 1.0
    m.frame_locked = frame == BODY_FRAME
    return m


def vehicle_markers(scene: VehicleScene, target_world_m, stamp: Time) -> MarkerArray:
    """Body mesh, legs, feet (body frame) and the pad under ``target_world_m`` (world frame)."""
    out = MarkerArray()
    body = _marker("body", 0, Marker.TRIANGLE_LIST, BODY_FRAME, stamp)
    body.scale.x = body.scale.y = body.scale.z = 1.0
    body.color = _color(BODY_RGB, scene.config.body_alpha)
    body.points = [_point(p) for p in scene.body_triangles_m]
    out.markers.append(body)
    for i, leg in enumerate(scene.legs):
        m = _marker("legs", i, Marker.CUBE, BODY_FRAME, stamp)
        _xyz(m.pose.position, leg.centre_m)
        _quat(m.pose.orientation, leg.q_body_box)
        _xyz(m.scale, leg.size_m)
        m.color = _color(LEG_RGB)
        out.markers.append(m)
    for i, foot in enumerate(scene.feet):
        m = _marker("feet", i, Marker.SPHERE, BODY_FRAME, stamp)
        _xyz(m.pose.position, foot.centre_m)
        m.scale.x = m.scale.y = m.scale.z = foot.diameter_m
        m.color = _color(LEG_RGB)
        out.markers.append(m)
    pad = _marker("pad", 0, Marker.CYLINDER, WORLD_FRAME, stamp)
    _xyz(pad.pose.position, scene.pad_centre_m(target_world_m))
    _xyz(pad.scale, scene.pad_size_m)
    pad.color = _color(PAD_RGB)
    out.markers.append(pad)
    return out


def _arrow(ns: str, marker_id: int, arrow: Arrow, rgb, diameter_m: float, stamp: Time) -> Marker:
    m = _marker(ns, marker_id, Marker.ARROW, BODY_FRAME, stamp)
    if arrow.length_m < MIN_ARROW_M:
        m.action = Marker.DELETE
        return m
    m.points = [_point(arrow.start_m), _point(arrow.end_m)]
    m.scale.x = diameter_m
    m.scale.y = HEAD_DIAMETER * diameter_m
    m.scale.z = min(HEAD_LENGTH * diameter_m, 0.5 * arrow.length_m)
    m.color = _color(rgb)
    return m


def thrust_markers(scene: VehicleScene, upper_n, lower_n, stamp: Time) -> MarkerArray:
    """Eight arrows (ids 0-3 upper, 4-7 lower), scaled by the applied thrusts."""
    d = scene.config.arrow_diameter_m
    arrows = scene.thrust_arrows(upper_n, lower_n)
    n_upper = len(np.atleast_1d(upper_n))
    out = MarkerArray()
    for i, arrow in enumerate(arrows):
        rgb = UPPER_THRUST_RGB if i < n_upper else LOWER_THRUST_RGB
        out.markers.append(_arrow("thrust", i, arrow, rgb, d, stamp))
    return out


def wrench_markers(scene: VehicleScene, force_body_n, torque_body_n_m, stamp: Time) -> MarkerArray:
    """The desired force (id 0) and torque (id 1) at the centre-of-mass estimate."""
    d = scene.config.arrow_diameter_m
    force, torque = scene.wrench_arrows(force_body_n, torque_body_n_m)
    out = MarkerArray()
    out.markers.append(_arrow("wrench", 0, force, FORCE_RGB, d, stamp))
    out.markers.append(_arrow("wrench", 1, torque, TORQUE_RGB, d, stamp))
    return out


# --- tracking -----------------------------------------------------------------------------------


def tracking_msg(
    errors: Tracking,
    *,
    episode: int,
    tick: int,
    t_s: float,
    thrust_total_n: float,
    residual_q_n: float,
    stamp: Time,
) -> TrackingError:
    msg = TrackingError()
    msg.header.stamp = stamp
    msg.header.frame_id = WORLD_FRAME
    msg.episode = int(episode)
    msg.tick = int(tick)
    msg.t_s = float(t_s)
    _xyz(msg.position_error_m, errors.position_error_m)
    msg.position_error_norm_m = errors.position_error_norm_m
    _xyz(msg.velocity_error_m_s, errors.velocity_error_m_s)
    msg.velocity_error_norm_m_s = errors.velocity_error_norm_m_s
    msg.attitude_error_deg = float(errors.attitude_error_deg)
    msg.mass_error_kg = float(errors.mass_error_kg)
    msg.thrust_total_n = float(thrust_total_n)
    msg.residual_q_n = float(residual_q_n)
    return msg
