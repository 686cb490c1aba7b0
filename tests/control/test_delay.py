"""Delay compensation: the prediction by hand, and against an independently simulated delayed
point mass (where the predictor must give the true future state exactly)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from numpy.testing import assert_allclose

from lander_control.delay import AgeEstimator, DelayCompensator, predict_state
from lander_core.types import VehicleState

pytestmark = pytest.mark.pure

DT_S = 1.0 / 60.0
UPRIGHT = np.array([0.0, 0.0, 0.0, 1.0])


def state(tick: int, pos, vel, q=UPRIGHT, omega=(0.0, 0.0, 0.0)) -> VehicleState:
    return VehicleState(
        t_s=tick * DT_S, tick=tick, pos_world_m=np.asarray(pos, dtype=float),
        vel_world_m_s=np.asarray(vel, dtype=float), q_world_body=np.asarray(q, dtype=float),
        omega_world_rad_s=np.asarray(omega, dtype=float), mass_kg=2000.0,
        com_body_m=np.zeros(3),
    )  # fmt: skip


def test_constant_acceleration_gives_the_closed_form_and_keeps_the_tick():
    s = state(7, [1.0, 2.0, 30.0], [3.0, -1.0, -4.0])
    a = np.array([0.5, 0.0, -2.0])
    n = 6
    p = predict_state(s, [(a, np.zeros(3))] * n, DT_S)
    tau = n * DT_S
    assert_allclose(p.pos_world_m, s.pos_world_m + s.vel_world_m_s * tau + 0.5 * a * tau**2)
    assert_allclose(p.vel_world_m_s, s.vel_world_m_s + a * tau)
    assert p.tick == 7 and p.t_s == pytest.approx(s.t_s + tau)
    assert_allclose(p.q_world_body, UPRIGHT)
    assert predict_state(s, [], DT_S) is s


def test_steps_of_different_accelerations_are_integrated_one_after_the_other():
    s = state(0, [0.0, 0.0, 0.0], [1.0, 0.0, 0.0])
    a1, a2 = np.array([2.0, 0.0, 0.0]), np.array([-4.0, 0.0, 0.0])
    p = predict_state(s, [(a1, np.zeros(3)), (a2, np.zeros(3))], 0.5)
    # by hand: after 0.5 s x = 0.5 + 0.25 = 0.75, v = 2; after 1 s x = 0.75 + 1 - 0.5 = 1.25
    assert p.pos_world_m[0] == pytest.approx(1.25) and p.vel_world_m_s[0] == pytest.approx(0.0)


def test_a_constant_rate_turns_the_attitude_about_its_world_axis():
    q0 = np.array([math.sin(0.1), 0.0, 0.0, math.cos(0.1)])  # tilted 0.2 rad about x
    omega = np.array([0.0, 0.0, 0.6])
    n = 30
    p = predict_state(state(0, [0, 0, 0], [0, 0, 0], q0, omega), [(np.zeros(3),) * 2] * n, DT_S)
    angle = 0.6 * n * DT_S
    turn = np.array([0.0, 0.0, math.sin(angle / 2), math.cos(angle / 2)])
    # the product turn * q0 (Hamilton, x y z w), written out
    x1, y1, z1, w1 = turn
    x2, y2, z2, w2 = q0
    expected = np.array([
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
    ])  # fmt: skip
    assert_allclose(p.q_world_body, expected, atol=1e-12)
    assert_allclose(p.omega_world_rad_s, omega)


def test_a_constant_angular_acceleration_from_rest_turns_by_half_beta_tau_squared():
    beta = np.array([0.0, 0.9, 0.0])
    n = 24
    p = predict_state(state(0, [0, 0, 0], [0, 0, 0]), [(np.zeros(3), beta)] * n, DT_S)
    tau = n * DT_S
    half = 0.5 * 0.9 * tau**2 / 2.0
    assert_allclose(p.q_world_body, [0.0, math.sin(half), 0.0, math.cos(half)], atol=1e-12)
    assert_allclose(p.omega_world_rad_s, beta * tau)


def test_the_expected_age_is_the_median_of_the_ages_flown():
    est = AgeEstimator(window=5)
    assert est.age_ticks == 0.0 and est.delay_s == 0.0
    for tick in range(10):
        est.state_seen(tick, tick * DT_S)
        est.command_sent(tick + 1, tick)  # command tick + 1 from state tick
    for step, age in zip(range(3, 10), [3, 3, 1, 3, 9, 2, 3], strict=True):
        est.applied(step, step - age + 1)  # flew the command of state step - age
    assert est.age_ticks == 3.0  # the last five: 1, 3, 9, 2, 3
    assert est.tick_s == pytest.approx(DT_S) and est.delay_s == pytest.approx(3 * DT_S)


@pytest.mark.parametrize("age", [1, 4, 9])
def test_the_prediction_is_the_true_state_of_a_delayed_point_mass(age):
    """A point mass flies, over step k, the acceleration commanded from state k - age plus a
    steady disturbance; the compensator, told nothing but what the node sees, must predict
    from state s exactly the state of tick s + age."""
    rng = np.random.default_rng(5)
    disturbance = np.array([0.3, -0.2, 0.15])  # what the commands do not know: wind, say
    comp = DelayCompensator(window=20)
    pos, vel = np.zeros(3), np.array([1.0, 0.0, -3.0])
    commanded: dict[int, np.ndarray] = {}
    states: dict[int, VehicleState] = {}
    predictions: dict[int, VehicleState] = {}
    for k in range(120):
        s = state(k, pos, vel)
        states[k] = s
        comp.state_seen(s)
        predictions[k] = comp.predicted(s)
        commanded[k] = rng.normal(0.0, 2.0, 3)
        detail = SimpleNamespace(accel_des_world_m_s2=commanded[k], q_ddot_des=np.zeros(4))
        comp.command_sent(k + 1, s, detail)
        flown = max(k - age, 0)  # the oldest command flies until one old enough exists
        comp.applied(k, flown + 1)
        accel = commanded[flown] + disturbance
        pos = pos + vel * DT_S + 0.5 * accel * DT_S**2
        vel = vel + accel * DT_S
    assert comp.ages.age_ticks == age
    for k in range(60, 120 - age):
        assert_allclose(predictions[k].pos_world_m, states[k + age].pos_world_m, atol=1e-9)
        assert_allclose(predictions[k].vel_world_m_s, states[k + age].vel_world_m_s, atol=1e-9)
        assert predictions[k].tick == k
    mismatch, _ = comp.mismatch
    assert_allclose(mismatch, disturbance, atol=1e-9)


def test_no_prediction_without_an_age_or_for_a_broken_state():
    comp = DelayCompensator(window=5)
    s = state(3, [0, 0, 1], [0, 0, -1])
    assert comp.predicted(s) is s  # no age measured yet
    comp.state_seen(state(2, [0, 0, 1], [0, 0, -1]))
    comp.state_seen(s)
    detail = SimpleNamespace(accel_des_world_m_s2=np.zeros(3), q_ddot_des=np.zeros(4))
    comp.command_sent(1, s, detail)
    comp.applied(5, 1)  # age 2
    bad = state(4, [math.nan, 0, 1], [0, 0, -1])
    assert comp.predicted(bad) is bad
    assert comp.predicted(s) is not s
    comp.reset()
    assert comp.ages.age_ticks == 2.0  # the ages carry over; the tables do not
    assert comp.predicted(s) is s
