"""What the 3D view draws and the standard-message quantities, against hand calculations."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from lander_core import rotations
from lander_core.profile import load_profile
from lander_core.types import FlightPhase, GuidancePath, VehicleState
from lander_core.validate import ConfigError
from lander_viz.scene import VehicleScene, ViewConfig, body_pose, leg_orientation, tracking

# the scene is built with the simulator's geometry modules, which load pybullet with them
pytestmark = pytest.mark.sim

UPRIGHT = np.array([0.0, 0.0, 0.0, 1.0])


@pytest.fixture(scope="module")
def profile():
    return load_profile("gfoldlander")


@pytest.fixture(scope="module")
def scene(profile):
    return VehicleScene.from_profile(profile)


def _state(**kw) -> VehicleState:
    base = dict(
        t_s=0.0,
        tick=0,
        pos_world_m=np.zeros(3),
        vel_world_m_s=np.zeros(3),
        q_world_body=UPRIGHT,
        omega_world_rad_s=np.zeros(3),
        mass_kg=2000.0,
        com_body_m=np.zeros(3),
        phase=FlightPhase.FLYING,
    )
    base.update(kw)
    return VehicleState(**base)


def test_the_body_origin_sits_above_a_low_centre_of_mass():
    s = _state(pos_world_m=np.array([1.0, 2.0, 3.0]), com_body_m=np.array([0.0, 0.0, -0.35]))
    pose = body_pose(s)
    assert_allclose(pose.origin_world_m, [1.0, 2.0, 3.35])
    assert_allclose(pose.q_world_body, UPRIGHT)


def test_the_twist_is_the_body_origins_velocity_in_body_axes():
    # yawed 90 deg: body x is world y; spinning about world z at 1 rad/s; c_b = 0.1 m along body x
    q = rotations.exp_map(np.array([0.0, 0.0, math.pi / 2]))
    s = _state(
        vel_world_m_s=np.array([0.0, 0.0, -2.0]),
        q_world_body=q,
        omega_world_rad_s=np.array([0.0, 0.0, 1.0]),
        com_body_m=np.array([0.1, 0.0, 0.0]),
    )
    pose = body_pose(s)
    # c_b in the world is (0, 0.1, 0); O_b = r - that; v_Ob = v - w x (0, 0.1, 0) = (0.1, 0, -2)
    assert_allclose(pose.origin_world_m, [0.0, -0.1, 0.0], atol=1e-12)
    # in body axes (x_b = y_w, y_b = -x_w): (0, -0.1, -2)
    assert_allclose(pose.vel_body_m_s, [0.0, -0.1, -2.0], atol=1e-12)
    assert_allclose(pose.omega_body_rad_s, [0.0, 0.0, 1.0], atol=1e-12)


def test_leg_boxes_turn_like_the_simulators_legs(profile, scene):
    from lander_sim.vehicle import LegGeometry

    legs = LegGeometry.from_profile(profile)
    want = legs.rotations_body(np.full(4, legs.deploy_rad))
    for i, box in enumerate(scene.legs):
        assert_allclose(rotations.matrix(box.q_body_box), want[i], atol=1e-12)
    assert_allclose(
        [b.size_m for b in scene.legs],
        [[legs.thickness_m, legs.width_m, legs.length_m]] * 4,
    )
    assert_allclose([f.diameter_m for f in scene.feet], [2 * legs.foot_radius_m] * 4)


def test_leg_orientation_without_joint_angle_is_the_azimuth_turn():
    assert_allclose(
        rotations.matrix(leg_orientation(math.pi / 2, 0.0)),
        [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
        atol=1e-12,
    )


def test_the_body_mesh_is_the_profiles_ovoid(profile, scene):
    body = profile.body
    z = scene.body_vertices_m[:, 2]
    assert_allclose([z.min(), z.max()], [-body.length_m / 2, body.length_m / 2])
    radius = np.hypot(scene.body_vertices_m[:, 0], scene.body_vertices_m[:, 1])
    assert radius.max() == pytest.approx(body.radius_m, rel=1e-3)
    assert scene.body_triangles_m.shape == (3 * scene.body_faces.shape[0], 3)


def test_the_pad_lies_on_the_ground_under_the_target(scene):
    centre = scene.pad_centre_m(np.array([5.0, -3.0, 0.0]))
    top = centre[2] + scene.pad_size_m[2] / 2
    assert_allclose(centre[:2], [5.0, -3.0])
    # the vehicle at rest has its centre of mass rest_com_height_m above the ground
    assert top == pytest.approx(0.0 - scene.rest_com_height_m)


def test_thrust_arrows_scale_with_thrust_and_end_at_the_nozzles(scene):
    rho_2 = scene.max_thrust_n
    upper = np.array([rho_2, 0.0, 0.0, 0.0])
    lower = np.array([0.0, 0.0, 0.0, rho_2 / 2])
    arrows = scene.thrust_arrows(upper, lower)
    assert len(arrows) == 8
    length = scene.config.thrust_arrow_m
    assert [a.length_m for a in arrows] == pytest.approx([length, 0, 0, 0, 0, 0, 0, length / 2])
    for a, position, direction in zip(
        arrows, scene.thruster_positions_m, scene.thruster_directions, strict=True
    ):
        assert_allclose(a.end_m, position)
        if a.length_m:
            assert_allclose((a.end_m - a.start_m) / a.length_m, direction, atol=1e-12)


def test_wrench_arrows_start_at_the_centre_of_mass_estimate(scene):
    force = np.array([0.0, 0.0, scene.max_total_thrust_n])
    torque = np.array([scene.torque_reference_n_m, 0.0, 0.0])
    f, m = scene.wrench_arrows(force, torque)
    assert_allclose(f.start_m, scene.com_estimate_m)
    assert_allclose(f.end_m - f.start_m, [0.0, 0.0, scene.config.force_arrow_m])
    assert_allclose(m.end_m - m.start_m, [scene.config.torque_arrow_m, 0.0, 0.0])


def test_view_config_names_a_bad_value():
    with pytest.raises(ConfigError, match="thrust_arrow_m"):
        ViewConfig.from_mapping({"thrust_arrow_m": -1.0})
    with pytest.raises(ConfigError, match="unknown key"):
        ViewConfig.from_mapping({"thrust_arow_m": 1.0})


def _path() -> GuidancePath:
    t = np.array([0.0, 10.0])
    return GuidancePath(
        t_s=t,
        pos_world_m=np.array([[0.0, 0.0, 100.0], [0.0, 0.0, 0.0]]),
        vel_world_m_s=np.array([[0.0, 0.0, -10.0], [0.0, 0.0, -10.0]]),
        accel_thrust_m_s2=np.zeros((2, 3)),
        mass_kg=np.array([2000.0, 1900.0]),
        sigma_m_s2=np.zeros(2),
    )


def test_tracking_on_the_path_is_zero_and_an_offset_is_the_error():
    path = _path()
    on = _state(t_s=5.0, pos_world_m=np.array([0.0, 0.0, 50.0]),
                vel_world_m_s=np.array([0.0, 0.0, -10.0]), mass_kg=1950.0)  # fmt: skip
    e = tracking(on, path)
    assert e.position_error_norm_m == pytest.approx(0.0)
    assert e.velocity_error_norm_m_s == pytest.approx(0.0)
    assert e.mass_error_kg == pytest.approx(0.0)
    assert e.attitude_error_deg == pytest.approx(0.0)
    tilted = rotations.exp_map(np.array([math.radians(10.0), 0.0, 0.0]))
    off = _state(t_s=5.0, pos_world_m=np.array([3.0, 4.0, 50.0]),
                 vel_world_m_s=np.array([0.0, 0.0, -10.0]), q_world_body=tilted)  # fmt: skip
    e = tracking(off, path)
    assert_allclose(e.position_error_m, [3.0, 4.0, 0.0])
    assert e.position_error_norm_m == pytest.approx(5.0)
    assert e.attitude_error_deg == pytest.approx(10.0)


def test_the_attitude_error_is_against_the_commanded_reference_when_there_is_one():
    path = _path()
    tilted = rotations.exp_map(np.array([math.radians(10.0), 0.0, 0.0]))
    state = _state(t_s=5.0, pos_world_m=np.array([0.0, 0.0, 50.0]), q_world_body=tilted)
    assert tracking(state, path, q_ref=tilted).attitude_error_deg == pytest.approx(0.0, abs=1e-6)
    other = rotations.exp_map(np.array([0.0, math.radians(4.0), 0.0]))
    expected = math.degrees(rotations.angle_between(tilted.reshape(1, 4), other)[0])
    assert tracking(state, path, q_ref=other).attitude_error_deg == pytest.approx(expected)
    assert expected > 10.0  # neither 10 (upright) nor 4 (the reference's own tilt)


def test_a_path_that_starts_in_flight_is_read_at_the_time_since_its_start():
    # a re-plan's node times count from its own start: at episode time 7 s on a path that
    # started at 2 s, the reference is the path's t = 5 s (z = 50 m), not its t = 7 s (z = 30 m)
    path = _path()
    state = _state(t_s=7.0, pos_world_m=np.array([0.0, 0.0, 50.0]),
                   vel_world_m_s=np.array([0.0, 0.0, -10.0]), mass_kg=1950.0)  # fmt: skip
    late = tracking(state, path, start_s=2.0)
    assert late.position_error_norm_m == pytest.approx(0.0)
    assert late.mass_error_kg == pytest.approx(0.0)
    assert tracking(state, path).position_error_norm_m > 1.0
