"""The controller facade: hand cases, fallbacks, and closed loops on a rigid-body plant."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from control_plant import PlantState, RigidBodyPlant, hover_path, line_path, run_closed_loop
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation

from lander_control import ControllerConfig, LanderController, all_off_command
from lander_control.config import ReferenceMode
from lander_control.reference import PathReference
from lander_core import rotations as rot
from lander_core.types import VehicleState

pytestmark = pytest.mark.pure

START = np.array([40.0, 80.0, 100.0])
TARGET = np.array([-40.0, -10.0, -1.18])
T_F = 14.0


def state_at(
    pos, vel=(0.0, 0.0, 0.0), q=rot.IDENTITY, omega=(0.0, 0.0, 0.0), mass=2000.0, tick=7
) -> VehicleState:
    return VehicleState(
        t_s=0.0,
        tick=tick,
        pos_world_m=np.asarray(pos, dtype=float),
        vel_world_m_s=np.asarray(vel, dtype=float),
        q_world_body=np.asarray(q, dtype=float),
        omega_world_rad_s=np.asarray(omega, dtype=float),
        mass_kg=mass,
        com_body_m=np.zeros(3),
    )


def test_zero_error_gives_the_feedforward_wrench(paper) -> None:
    path = line_path(paper, START, TARGET, T_F)
    ctrl = LanderController(paper, ControllerConfig.from_mapping({"reference_mode": "time"}), path)
    j = 60
    mass = float(path.mass_kg[j])
    cmd = ctrl.compute(
        state_at(path.pos_world_m[j], path.vel_world_m_s[j], mass=mass), float(path.t_s[j])
    )
    d = ctrl.last_detail
    assert cmd.t_ref_s == pytest.approx(path.t_s[j])
    assert_allclose(
        d.accel_des_world_m_s2, path.accel_thrust_m_s2[j] + paper.gravity_m_s2, atol=1e-12
    )
    assert_allclose(d.wrench.force_body_n, mass * path.accel_thrust_m_s2[j], rtol=1e-12)  # m u
    assert_allclose(d.wrench.torque_body_n_m, 0.0, atol=0)
    assert_allclose(ctrl.matrix @ cmd.all_n, d.wrench.vector, atol=1e-6)


def test_hover_at_planned_mass_is_symmetric_and_residual_counts_the_clip(paper) -> None:
    path = hover_path(paper, [0.0, 0.0, 20.0], 5.0)
    ctrl = LanderController(paper, ControllerConfig(), path)
    m = paper.wet_mass_kg
    cmd = ctrl.compute(state_at([0.0, 0.0, 20.0], mass=m, tick=42), 1.0)
    weight = m * 9.81
    assert_allclose(cmd.lower_n, weight / 4, rtol=1e-9)
    assert_allclose(cmd.upper_n, 0.0, atol=1e-6)
    assert cmd.state_tick == 42 and cmd.tick == 0
    # the paper's clip raises each lower thruster from 5954 N to rho_1 = 7282.8 N: |Q| = 4 x excess
    rho_1 = paper.thrusters.clip.min_on_n
    assert weight / 4 < rho_1
    assert cmd.residual_q_n == pytest.approx(4 * rho_1 - weight, rel=1e-9)


def test_default_failure_policy_is_the_closest_reachable_wrench() -> None:
    # guidance paths can open with a thrust direction an upright vehicle cannot produce; repeating
    # the previous command there (none yet: all off) would drop the vehicle
    assert ControllerConfig().on_failure.value == "bounded_lsq"


def test_no_path_and_bad_state_are_all_off(paper) -> None:
    ctrl = LanderController(paper, ControllerConfig(), None)
    cmd = ctrl.compute(state_at([0.0, 0.0, 5.0]), 0.5)
    assert not np.any(cmd.all_n) and ctrl.stats.no_path == 1
    ctrl.reset(hover_path(paper, [0.0, 0.0, 5.0], 3.0))
    cmd = ctrl.compute(state_at([np.nan, 0.0, 5.0]), 0.5)
    assert not np.any(cmd.all_n) and ctrl.stats.invalid_states == 1 and ctrl.stats.solves == 0
    off = all_off_command(t_s=2.0, state_tick=9)
    assert off.all_n.shape == (8,) and not np.any(off.all_n) and off.state_tick == 9


@pytest.mark.parametrize("policy", ["previous", "bounded_lsq"])
def test_failed_solve_falls_back_and_is_counted(paper, policy) -> None:
    path = hover_path(paper, [0.0, 0.0, 20.0], 5.0)
    ctrl = LanderController(paper, ControllerConfig.from_mapping({"on_failure": policy}), path)
    first = ctrl.compute(state_at([0.0, 0.0, 20.0]), 0.0)
    assert ctrl.stats.failed_solves == 0
    # climbing at 3 m/s: K_d * -3 = -15 m/s^2 asks for a downward thrust no thruster can give
    second = ctrl.compute(state_at([0.0, 0.0, 20.0], vel=[0.0, 0.0, 3.0]), 1 / 60)
    assert ctrl.last_detail.wrench.force_body_n[2] < 0.0
    assert ctrl.stats.failed_solves == 1 and ctrl.stats.solves == 2
    assert ctrl.last_detail.used_fallback
    if policy == "previous":
        assert_allclose(second.all_n, first.all_n, atol=0)
        assert ctrl.stats.fallback_previous == 1
    else:
        assert_allclose(second.all_n, 0.0, atol=1e-9)  # closest reachable: everything off
        assert ctrl.stats.fallback_lsq == 1
    assert sum(ctrl.stats.failure_messages.values()) == 1
    # still out of reach on the next tick: bounded least squares shows it and SLSQP is skipped
    third = ctrl.compute(state_at([0.0, 0.0, 20.0], vel=[0.0, 0.0, 3.0]), 2 / 60)
    if policy == "bounded_lsq":
        assert ctrl.stats.unreachable == 1 and ctrl.stats.solves == 2
        assert ctrl.last_detail.allocation is None
        assert_allclose(third.all_n, 0.0, atol=1e-9)
    else:
        assert ctrl.stats.failed_solves == 2 and ctrl.stats.fallback_previous == 2
    # back in reach: SLSQP again, and its answer is used
    ctrl.compute(state_at([0.0, 0.0, 20.0]), 3 / 60)
    assert not ctrl.last_detail.used_fallback and ctrl.last_detail.allocation.success
    ctrl.reset(path)
    assert ctrl.stats.failed_solves == 0 and ctrl.stats.ticks == 0


# -- closed loops on the rigid-body plant of control_plant.py -------------------------------------


def fly(
    profile,
    path,
    cfg: dict,
    duration_s: float,
    *,
    start=START,
    q0=rot.IDENTITY,
    rate_hz=60.0,
    **plant_kw,
):
    ctrl = LanderController(profile, ControllerConfig.from_mapping(cfg), path)
    plant = RigidBodyPlant(
        profile,
        PlantState(
            np.array(start, dtype=float),
            np.zeros(3),
            np.asarray(q0, dtype=float),
            np.zeros(3),
            profile.wet_mass_kg,
        ),
        **plant_kw,
    )
    return ctrl, run_closed_loop(ctrl, plant, duration_s, rate_hz)


def tilt_deg(log) -> np.ndarray:
    return np.degrees([rot.angle_between(q, rot.IDENTITY) for q in log["q"]])


def test_hover_recovery_follows_the_designed_linear_loop(gfold) -> None:
    """Offset 0.71 m and tilted 5 deg: the error decays as e'' + 5 e' + 3 e = 0 predicts."""
    hold = np.array([0.0, 0.0, 50.0])
    offset = np.array([0.5, -0.3, 0.4])
    q0 = Rotation.from_rotvec(np.radians(5.0) * np.array([0.6, 0.8, 0.0])).as_quat()
    ctrl, log = fly(gfold, hover_path(gfold, hold, 10.0), {}, 10.0, start=hold + offset, q0=q0)
    t = log["t"]
    p1, p2 = (-5 + np.sqrt(13)) / 2, (-5 - np.sqrt(13)) / 2
    predicted = ((p2 * np.exp(p1 * t) - p1 * np.exp(p2 * t)) / (p2 - p1))[:, None] * offset
    err = log["pos"] - hold
    # 60 Hz zero-order hold and the thrusters' on/off band cost a few millimetres at most
    assert np.abs(err - predicted).max() < 5e-3
    assert np.linalg.norm(err[-1]) < 5e-3
    tilt = tilt_deg(log)
    assert tilt[-1] < 0.05 and tilt.max() <= 5.0 + 1e-9
    assert ctrl.stats.failed_solves == 0


@pytest.fixture(scope="module")
def tracked(gfold):
    path = line_path(gfold, START, TARGET, T_F)
    runs = {
        "kdtree": fly(gfold, path, {}, T_F + 4.0),
        "time": fly(gfold, path, {"reference_mode": "time"}, T_F + 4.0),
        "fuel": fly(gfold, path, {"allocation_method": "slsqp_fuel"}, T_F + 4.0),
    }
    return path, runs


@pytest.mark.parametrize("mode", ["kdtree", "time", "fuel"])
def test_line_path_is_tracked_and_the_target_held(tracked, gfold, mode) -> None:
    path, runs = tracked
    ctrl, log = runs[mode]
    # distance to the reference the controller used (kdtree: cross-track), over the flight
    assert np.linalg.norm(log["pos"] - log["ref_pos"], axis=1).max() < 0.05
    # against the time-indexed path: how far behind or ahead of schedule the vehicle flies
    timed = PathReference(path, ReferenceMode.TIME)
    lag = [
        np.linalg.norm(timed.at_time(t).pos_world_m - p)
        for t, p in zip(log["t"], log["pos"], strict=True)
    ]
    assert max(lag) < 0.1
    assert np.linalg.norm(log["vel"][-1]) < 1e-2
    assert tilt_deg(log).max() < 2.0
    assert np.all(np.diff(log["t_ref"]) >= 0.0)
    assert ctrl.stats.failed_solves == 0
    assert ctrl.stats.holding_ticks > 0
    miss = np.linalg.norm(log["pos"][-1] - TARGET)
    if mode == "fuel":
        # least fuel leaves the idle upper thrusters at zero, and the plant switches requests
        # under off_below_n off: a lateral correction smaller than one thruster's minimum is not
        # made, so the hold has a dead band of about min_on / (m K_p)
        clip = gfold.thrusters.clip
        assert miss < clip.off_below_n / (log["mass"][-1] * 3.0)
    else:
        assert miss < 0.01


def test_fuel_aware_allocation_saves_propellant(tracked) -> None:
    path, runs = tracked
    used = {k: runs[k][1]["mass"][0] - runs[k][1]["mass"][-1] for k in ("kdtree", "fuel")}
    # the printed problem keeps every upper thruster lit; the least-fuel one switches one off
    assert used["fuel"] < 0.8 * used["kdtree"]
    upper_min = runs["fuel"][1]["thrust"][:, :4].min(axis=1)
    assert np.median(upper_min) < 1e-6 * path.mass_kg[0]


def test_lateral_centre_of_mass_error_gives_the_predicted_steady_tilt(gfold) -> None:
    """C_b is 2 cm off C~_b along X: the lower thrust's torque about the true centre of mass is
    balanced by the attitude PD, K_p I~_yy theta = delta m g cos(theta), with I~ = (m / m_b) I_b,0,
    so theta does not depend on the mass. Ideal thrusters (no clip) isolate the estimator."""
    from scipy.optimize import brentq

    from lander_control.ik import dry_inertia_estimate

    delta = 0.02
    hold = np.array([0.0, 0.0, 50.0])
    ctrl, log = fly(
        gfold,
        hover_path(gfold, hold, 20.0),
        {},
        20.0,
        start=hold,
        com_body_m=np.array([delta, 0.0, 0.0]),
        apply_clip=False,
    )
    g = -gfold.gravity_m_s2[2]
    c = delta * gfold.body.dry_mass_kg * g / (3.0 * dry_inertia_estimate(gfold.body)[1])
    theta = brentq(lambda x: x - c * np.cos(x), 0.0, 1.0)
    rotvec = rot.log_map(log["q"][-1])
    assert rotvec[1] == pytest.approx(theta, abs=np.radians(0.01))  # tilted about +Y
    assert abs(rotvec[0]) < 1e-9 and abs(rotvec[2]) < 1e-9
    assert np.linalg.norm(log["pos"][-1] - hold) < 1e-3  # position still held (no bias)


def test_robust_to_wrong_centre_of_mass_height_and_inertia_at_120_hz(gfold) -> None:
    """The tank drains along the axis: true C_b 10 cm below C~_b, true inertia 30 % above I~."""
    path = line_path(gfold, START, TARGET, T_F)
    ctrl, log = fly(
        gfold,
        path,
        {"reference_mode": "time", "rate_hz": 120.0},
        T_F + 4.0,
        rate_hz=120.0,
        com_body_m=np.array([0.0, 0.0, -0.10]),
        inertia_scale=1.3,
    )
    timed = PathReference(path, ReferenceMode.TIME)
    lag = [
        np.linalg.norm(timed.at_time(t).pos_world_m - p)
        for t, p in zip(log["t"], log["pos"], strict=True)
    ]
    assert max(lag) < 0.2
    assert np.linalg.norm(log["pos"][-1] - TARGET) < 0.01
    assert tilt_deg(log).max() < 5.0
    assert ctrl.stats.failed_solves == 0


def test_reset_starts_a_new_episode(gfold) -> None:
    path = line_path(gfold, START, TARGET, T_F)
    ctrl = LanderController(gfold, ControllerConfig(), path)
    ctrl.compute(state_at(path.pos_world_m[150], mass=gfold.wet_mass_kg), 10.0)
    assert ctrl.reference.node_index == 150
    ctrl.reset(replace(path))
    assert ctrl.reference.node_index == 0 and ctrl.stats.ticks == 0


def test_kdtree_reference_waits_for_the_vehicle(gfold) -> None:
    """A minimum-jerk path starts at rest with zero acceleration: the KD-tree reference, found
    at the vehicle's own position, gives no feedforward and no error, so the vehicle hovers at
    r_0; the time-indexed reference runs ahead and pulls it along."""
    path = line_path(gfold, START, TARGET, T_F, law="quintic")
    _, held = fly(gfold, path, {}, 3.0)
    _, moved = fly(gfold, path, {"reference_mode": "time"}, 3.0)
    assert np.linalg.norm(held["pos"][-1] - START) < 0.01
    assert np.all(held["t_ref"] == 0.0)
    planned = PathReference(path, ReferenceMode.TIME).at_time(moved["t"][-1]).pos_world_m
    assert np.linalg.norm(moved["pos"][-1] - START) > 5.0
    assert np.linalg.norm(moved["pos"][-1] - planned) < 0.05


def _on_ground(state: VehicleState, feet: tuple[bool, bool, bool, bool]) -> VehicleState:
    return replace(state, foot_contacts=feet)


def test_engine_cutoff_on_four_feet_is_final_for_the_episode(paper) -> None:
    path = hover_path(paper, [0.0, 0.0, 20.0], 5.0)
    ctrl = LanderController(paper, ControllerConfig(), path)
    hover = state_at([0.0, 0.0, 20.0], mass=paper.wet_mass_kg)
    three = ctrl.compute(_on_ground(hover, (True, True, True, False)), 1.0)
    assert three.lower_n.sum() > 0.9 * paper.wet_mass_kg * 9.81  # three feet: still flying
    four = ctrl.compute(_on_ground(hover, (True, True, True, True)), 1.1)
    assert not np.any(four.all_n)
    bounced = ctrl.compute(hover, 1.2)  # a foot lifts again: the engines stay off
    assert not np.any(bounced.all_n) and ctrl.stats.cutoff_ticks == 2
    ctrl.reset(path)  # a new episode lights them again
    assert ctrl.compute(hover, 0.0).lower_n.sum() > 0.9 * paper.wet_mass_kg * 9.81


def test_engine_cutoff_none_keeps_flying_on_the_ground(paper) -> None:
    path = hover_path(paper, [0.0, 0.0, 20.0], 5.0)
    config = ControllerConfig.from_mapping({"engine_cutoff": "none"})
    ctrl = LanderController(paper, config, path)
    hover = state_at([0.0, 0.0, 20.0], mass=paper.wet_mass_kg)
    cmd = ctrl.compute(_on_ground(hover, (True, True, True, True)), 1.0)
    assert cmd.lower_n.sum() > 0.9 * paper.wet_mass_kg * 9.81 and ctrl.stats.cutoff_ticks == 0


def test_attitude_from_thrust_lets_the_main_thrust_do_the_lateral_work(gfold) -> None:
    """The line path asks for up to about 20 degrees of lateral thrust, the most at release.
    Upright, the upper thrusters make all of it; with the body's +Z along the commanded force they
    only bridge the first seconds, while the body turns from upright, and then the body follows
    the plan's thrust direction with the upper thrusters off; the propellant is the plan's."""
    path = line_path(gfold, START, TARGET, T_F)
    common = {"reference_mode": "time", "allocation_method": "miqp", "miqp_fuel_weight": 0.001}
    thrust_cfg = {**common, "attitude_reference": "thrust", "attitude_max_tilt_deg": 30.0}
    runs = {
        "upright": fly(gfold, path, common, T_F),
        "thrust": fly(gfold, path, thrust_cfg, T_F),
    }
    upper_share = {
        k: log["thrust"][:, :4].sum() / log["thrust"].sum() for k, (_, log) in runs.items()
    }
    used = {k: log["mass"][0] - log["mass"][-1] for k, (_, log) in runs.items()}
    assert upper_share["upright"] > 0.1
    assert upper_share["thrust"] < 0.5 * upper_share["upright"]
    turned = runs["thrust"][1]["thrust"][runs["thrust"][1]["t"] > 2.0]
    print(f"upper share: upright {upper_share['upright']:.3f}, thrust {upper_share['thrust']:.3f}"
          f", thrust after 2 s {turned[:, :4].sum() / turned.sum():.4f}")  # fmt: skip
    assert turned[:, :4].sum() / turned.sum() < 0.005
    assert used["thrust"] < 0.95 * used["upright"]
    assert used["thrust"] == pytest.approx(path.mass_kg[0] - path.mass_kg[-1], rel=0.05)
    ctrl, log = runs["thrust"]
    # once turned (20 deg at 20 deg/s, from rest), body +Z points along the planned thrust
    planned = np.array(
        [[np.interp(t, path.t_s, path.accel_thrust_m_s2[:, j]) for j in range(3)] for t in log["t"]]
    )
    body_z = np.array([rot.rotate(q, np.array([0.0, 0.0, 1.0])) for q in log["q"]])
    cosine = np.sum(body_z * planned, axis=1) / np.linalg.norm(planned, axis=1)
    off_deg = np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0)))
    late = log["t"] > 2.5
    assert off_deg[late].max() < 1.5
    assert tilt_deg(runs["thrust"][1]).max() > 8.0  # it really tilts
    timed = PathReference(path, ReferenceMode.TIME)
    lag = [
        np.linalg.norm(timed.at_time(t).pos_world_m - p)
        for t, p in zip(log["t"], log["pos"], strict=True)
    ]
    assert max(lag) < 0.1
    detail = ctrl.last_detail
    assert detail.attitude is not None and detail.attitude.tilt_rad < np.radians(30.0)
