"""The thrust-following attitude reference: hand cases, limits, yaw, and its feedforward."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation

from lander_control.attitude_reference import (
    AttitudeLimits,
    ThrustAttitudeReference,
    left_jacobian,
    left_jacobian_rate,
    tilt_vector,
    yaw_of,
)
from lander_core import rotations as rot

pytestmark = pytest.mark.pure

DT = 1.0 / 60.0
LIMITS = AttitudeLimits(
    max_tilt_rad=math.radians(30.0),
    max_rate_rad_s=math.radians(30.0),
    max_accel_rad_s2=math.radians(90.0),
    bandwidth_rad_s=6.0,
)


def settle(ref: ThrustAttitudeReference, force, seconds: float = 5.0):
    target = None
    for _ in range(int(seconds / DT)):
        target = ref.update(np.asarray(force, dtype=float), DT)
    return target


def body_z(q: np.ndarray) -> np.ndarray:
    return rot.rotate(q, np.array([0.0, 0.0, 1.0]))


def test_thrust_straight_up_gives_identity() -> None:
    ref = ThrustAttitudeReference(LIMITS)
    ref.reset(rot.IDENTITY)
    first = ref.update(np.array([0.0, 0.0, 20000.0]), 0.0)
    later = settle(ref, [0.0, 0.0, 20000.0], 1.0)
    for target in (first, later):
        assert_allclose(target.q_world_body, rot.IDENTITY, atol=1e-15)
        assert_allclose(target.omega_world_rad_s, 0.0, atol=1e-15)
        assert_allclose(target.ang_accel_world_rad_s2, 0.0, atol=1e-15)
        assert target.tilt_rad == 0.0 and target.commanded_tilt_rad == 0.0


def test_a_tilted_thrust_gives_the_hand_computed_rotation() -> None:
    # force (1, 0, 1): 45 degrees from +Z towards +X, a rotation of +45 degrees about +Y, which is
    # the quaternion (0, sin 22.5 deg, 0, cos 22.5 deg)
    ref = ThrustAttitudeReference(replace_tilt(LIMITS, 60.0))
    ref.reset(rot.IDENTITY)
    target = settle(ref, [1000.0, 0.0, 1000.0])
    half = math.radians(22.5)
    assert_allclose(target.q_world_body, [0.0, math.sin(half), 0.0, math.cos(half)], atol=1e-9)
    assert_allclose(body_z(target.q_world_body), np.array([1.0, 0.0, 1.0]) / math.sqrt(2.0))
    assert target.commanded_tilt_rad == pytest.approx(math.radians(45.0))
    # force (0, -1, sqrt 3): 30 degrees towards -Y is +30 degrees about +X
    assert_allclose(tilt_vector(np.array([0.0, -1.0, math.sqrt(3.0)])), [math.pi / 6, 0.0, 0.0])


def replace_tilt(limits: AttitudeLimits, tilt_deg: float) -> AttitudeLimits:
    return AttitudeLimits(
        math.radians(tilt_deg),
        limits.max_rate_rad_s,
        limits.max_accel_rad_s2,
        limits.bandwidth_rad_s,
    )


@pytest.mark.parametrize(
    "force", [[1.0, 0.0, 0.0], [1.0, 1.0, 0.2], [0.3, -1.0, -1.0]], ids=["side", "steep", "down"]
)
def test_tilt_and_rate_limits_hold(force) -> None:
    ref = ThrustAttitudeReference(LIMITS)
    ref.reset(rot.IDENTITY)
    tilts, rates, accels = [], [], []
    for _ in range(int(4.0 / DT)):
        target = ref.update(np.asarray(force) * 1e4, DT)
        tilts.append(target.tilt_rad)
        rates.append(np.linalg.norm(target.omega_world_rad_s))
        accels.append(np.linalg.norm(target.ang_accel_world_rad_s2))
    assert max(tilts) <= LIMITS.max_tilt_rad * (1 + 1e-12)
    assert tilts[-1] == pytest.approx(LIMITS.max_tilt_rad, rel=1e-6)  # held at the limit
    assert max(rates) <= LIMITS.max_rate_rad_s * (1 + 1e-9)
    assert max(rates) == pytest.approx(LIMITS.max_rate_rad_s, rel=1e-6)  # the rate limit binds
    # the angular acceleration includes the Jacobian's rate term, second order in the tilt
    assert max(accels) <= LIMITS.max_accel_rad_s2 * 1.05
    # the horizontal direction of the force is kept
    axis = tilt_vector(np.asarray(force, dtype=float))
    z = body_z(target.q_world_body)
    horizontal = np.asarray(force[:2]) / np.linalg.norm(force[:2])
    assert_allclose(z[:2] / np.linalg.norm(z[:2]), horizontal, atol=1e-9)
    assert axis[2] == 0.0


def test_yaw_is_held() -> None:
    yaw0 = math.radians(40.0)
    q0 = Rotation.from_euler("z", yaw0).as_quat()
    ref = ThrustAttitudeReference(LIMITS)
    ref.reset(q0)
    target = settle(ref, [0.0, 5000.0, 10000.0])
    assert_allclose(yaw_of(target.q_world_body), q0, atol=1e-12)
    z = body_z(target.q_world_body)
    assert math.degrees(math.acos(z[2])) == pytest.approx(math.degrees(math.atan2(5, 10)))
    # the body's yaw about world Z did not change: its x axis projects at 40 degrees
    tilt_only = rot.multiply(target.q_world_body, rot.inverse(q0))
    assert_allclose(yaw_of(tilt_only), rot.IDENTITY, atol=1e-12)


def test_starts_from_the_vehicles_tilt_at_rest() -> None:
    q0 = Rotation.from_rotvec([0.1, -0.05, 0.3]).as_quat()
    ref = ThrustAttitudeReference(LIMITS)
    target = ref.update(np.array([0.0, 0.0, 1.0]), 0.0, q0)  # first call starts the model
    assert_allclose(body_z(target.q_world_body), body_z(q0), atol=1e-12)
    assert_allclose(target.omega_world_rad_s, 0.0, atol=0.0)


def test_rate_and_acceleration_feedforward_match_the_reference_motion() -> None:
    ref = ThrustAttitudeReference(LIMITS)
    ref.reset(rot.IDENTITY)
    targets = []
    for k in range(120):
        force = np.array([math.sin(0.05 * k), 0.5, 1.0]) * 1e4
        targets.append(ref.update(force, DT))
    # semi-implicit Euler: the step from a to b moves at the rate and acceleration b reports
    # (rho_b = rho_a + rho_dot_b dt, rho_dot_b = rho_dot_a + rho_ddot_b dt)
    moving = 0
    for a, b in zip(targets[:-1], targets[1:], strict=True):
        step = rot.log_map(rot.multiply(b.q_world_body, rot.inverse(a.q_world_body))) / DT
        assert_allclose(step, b.omega_world_rad_s, atol=1e-3 * np.linalg.norm(b.omega_world_rad_s))
        accel = (b.omega_world_rad_s - a.omega_world_rad_s) / DT
        scale = np.linalg.norm(b.ang_accel_world_rad_s2)
        assert_allclose(accel, b.ang_accel_world_rad_s2, atol=0.01 * scale + 1e-3)
        moving += np.linalg.norm(b.omega_world_rad_s) > 0.1
    assert moving > 60  # the reference really turned


def test_left_jacobian_and_its_rate_against_finite_differences() -> None:
    rho = np.array([0.2, -0.35, 0.0])
    rho_dot = np.array([0.4, 0.1, 0.0])
    h = 1e-6

    def rotation(r):
        return Rotation.from_rotvec(r).as_matrix()

    r_dot = (rotation(rho + h * rho_dot) - rotation(rho - h * rho_dot)) / (2 * h)
    w = r_dot @ rotation(rho).T
    assert_allclose([w[2, 1], w[0, 2], w[1, 0]], left_jacobian(rho) @ rho_dot, atol=1e-8)
    j_dot = (left_jacobian(rho + h * rho_dot) - left_jacobian(rho - h * rho_dot)) / (2 * h)
    assert_allclose(left_jacobian_rate(rho, rho_dot), j_dot, atol=1e-8)
    # small-angle series: continuous with the closed form
    tiny = np.array([3e-5, 0.0, 0.0])
    assert_allclose(left_jacobian(tiny), left_jacobian(tiny * 10.0), atol=1e-3)
    assert_allclose(left_jacobian(np.zeros(3)), np.eye(3), atol=0.0)


@pytest.mark.parametrize(
    ("key", "value", "match"),
    [
        ("max_tilt_rad", 0.0, "max_tilt_rad"),
        ("max_tilt_rad", math.pi / 2, "max_tilt_rad"),
        ("max_rate_rad_s", -1.0, "max_rate_rad_s"),
        ("bandwidth_rad_s", math.nan, "bandwidth_rad_s"),
    ],
)
def test_bad_limits_are_refused_by_name(key, value, match) -> None:
    values = {
        "max_tilt_rad": 0.3,
        "max_rate_rad_s": 0.5,
        "max_accel_rad_s2": 1.0,
        "bandwidth_rad_s": 4.0,
    }
    values[key] = value
    with pytest.raises(ValueError, match=match):
        AttitudeLimits(**values)
