"""In-flight re-planning, the controller's side: when it asks, what it does with the answer, and
that a new path takes over without a step in the commanded acceleration."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lander_control.config import ControllerConfig
from lander_control.controller import LanderController
from lander_control.reference import BlendedReference, PathReference
from lander_control.replanning import ReplanScheduler, ReplanSettings, Trigger, Verdict
from lander_core.problem import TerminalDescent
from lander_core.profile import load_profile
from lander_core.types import GuidancePath, GuidanceStatus, VehicleState

G = np.array([0.0, 0.0, -9.81])
TARGET = np.array([-40.0, -10.0, -1.18])
DESCENT = TerminalDescent(gate_height_m=2.0, speed_m_s=0.4)  # 5 s


def scheduler(**kw) -> ReplanScheduler:
    settings = ReplanSettings(**{"rate_hz": 2.0, **kw})
    return ReplanScheduler(settings, target_pos_m=TARGET, descent=DESCENT)


def ask_at(s: ReplanScheduler, t_s: float, *, pos=(0.0, 0.0, 50.0), ref=(0.0, 0.0, 50.0),
           path_end_s: float = 20.0):  # fmt: skip
    return s.due(t_s, np.array(pos), np.array(ref), np.zeros(3), G, path_end_s)


def test_rate_trigger_asks_every_period_and_never_while_one_is_pending():
    s = scheduler()
    times = np.arange(0.0, 4.0, 1.0 / 60.0)
    asked = []
    for t in times:
        ask = ask_at(s, t)
        if ask is not None:
            asked.append(round(ask.t_s, 6))
            s.sent(ask)
            s.answered(t, ok=True)
    assert asked == pytest.approx([0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5], abs=1.0 / 60.0)
    assert s.counts.sent == s.counts.used == 7
    pending = scheduler()
    first = ask_at(pending, 0.5)
    pending.sent(first)
    assert all(ask_at(pending, t) is None for t in (1.0, 1.5, 3.0))  # outstanding: no second


def test_the_ask_carries_the_time_left_and_the_planned_thrust():
    s = scheduler()
    ask = s.due(0.5, np.zeros(3) + 50, np.zeros(3) + 50, np.array([0.3, 0.0, 0.0]), G, 17.0)
    assert ask.trigger is Trigger.RATE
    assert ask.time_to_go_s == pytest.approx(16.5)
    np.testing.assert_allclose(ask.thrust_accel_m_s2, [0.3, 0.0, 9.81])  # u = r_ddot_ref - g


def test_error_trigger_asks_early_but_not_faster_than_the_minimum_interval():
    s = scheduler(error_m=0.5, min_interval_s=0.25)
    assert ask_at(s, 0.1, pos=(0.6, 0.0, 50.0)) is None  # 0.1 s after release: too soon
    ask = ask_at(s, 0.3, pos=(0.6, 0.0, 50.0))
    assert ask is not None and ask.trigger is Trigger.ERROR
    s.sent(ask)
    s.answered(0.3, ok=True)
    assert ask_at(s, 0.4, pos=(0.6, 0.0, 50.0)) is None
    assert ask_at(s, 0.56, pos=(0.4, 0.0, 50.0)) is None  # within the threshold, before 1 / rate
    assert ask_at(s, 0.8, pos=(0.0, 0.0, 50.0)).trigger is Trigger.RATE


def test_rate_zero_turns_every_trigger_off():
    s = scheduler(rate_hz=0.0, error_m=0.1)
    assert not s.settings.enabled
    assert all(ask_at(s, t, pos=(5.0, 0.0, 50.0)) is None for t in np.arange(0.0, 5.0, 0.1))


def test_gate_stops_replanning_for_good():
    s = scheduler(gate_margin_s=1.0)
    # path ends at 20 s, descent 5 s: the gate at 15 s, re-planning stops at 14 s
    assert ask_at(s, 13.5) is not None
    assert ask_at(s, 14.01) is None
    assert s.gate_passed_s == pytest.approx(14.01)
    # a later path that ends later does not reopen it
    assert ask_at(s, 14.6, path_end_s=30.0) is None
    # below the gate's height above the target, whatever the time left
    low = scheduler()
    assert ask_at(low, 0.5, pos=(0.0, 0.0, TARGET[2] + 1.9), path_end_s=100.0) is None


def test_late_and_failed_answers_are_counted_and_not_used():
    s = scheduler(deadline_s=0.25)
    s.sent(ask_at(s, 0.5))
    assert s.answered(0.70, ok=True) is Verdict.USED
    s.sent(ask_at(s, 1.0))
    assert s.answered(1.30, ok=True) is Verdict.LATE
    s.sent(ask_at(s, 1.5))
    assert s.answered(1.5, ok=False) is Verdict.FAILED
    assert (s.counts.sent, s.counts.used, s.counts.late, s.counts.failed) == (3, 1, 1, 1)
    assert s.counts.not_used == 2


# --- no step in the commanded acceleration at a switch -------------------------------------


def straight_path(start, vel, t_f=10.0, n=151, accel=(0.0, 0.0, 0.0)) -> GuidancePath:
    """A constant-acceleration path (thrust acceleration ``accel - g``)."""
    t = np.linspace(0.0, t_f, n)[:, None]
    a = np.asarray(accel, dtype=float)
    pos = np.asarray(start) + np.asarray(vel) * t + 0.5 * a * t**2
    u = np.tile(a - G, (n, 1))
    return GuidancePath(
        t_s=t[:, 0], pos_world_m=pos, vel_world_m_s=np.asarray(vel) + a * t,
        accel_thrust_m_s2=u, mass_kg=np.full(n, 2000.0), sigma_m_s2=np.linalg.norm(u, axis=1),
        status=GuidanceStatus.OPTIMAL, fuel_kg=0.0, gravity_m_s2=G,
    )  # fmt: skip


def state_at(t_s: float, pos, vel) -> VehicleState:
    return VehicleState(
        t_s=t_s, tick=int(round(t_s * 60)), pos_world_m=np.asarray(pos, dtype=float),
        vel_world_m_s=np.asarray(vel, dtype=float), q_world_body=np.array([0.0, 0.0, 0.0, 1.0]),
        omega_world_rad_s=np.zeros(3), mass_kg=2000.0, com_body_m=np.zeros(3),
    )  # fmt: skip


@pytest.fixture(scope="module")
def profile():
    return load_profile("gfoldlander")


def desired_accel(controller, state) -> np.ndarray:
    controller.compute(state, state.t_s)
    return controller.last_detail.accel_des_world_m_s2


def test_a_blended_switch_keeps_the_commanded_acceleration_continuous(profile):
    """The vehicle is 0.5 m off the release path when a re-plan from its state (a path through
    it, with another planned acceleration) takes over. Switched without a blend the desired
    acceleration jumps by K_p x 0.5 m plus the change of feedforward in one tick; blended over
    0.3 s (18 ticks) the switch tick keeps the old path's value and no tick changes it by more
    than a tenth of that jump."""
    config = ControllerConfig(reference_mode="time")
    old = straight_path([0.0, 0.0, 50.0], [0.0, 0.0, -2.0])
    t0 = 3.0
    pos0 = old.pos_world_m[45] + np.array([0.5, 0.0, 0.0])  # t = 3 s on a 1/15 s grid
    vel0 = np.array([0.0, 0.0, -2.0])
    a_new = np.array([-0.2, 0.0, 0.1])
    new = straight_path(pos0, vel0, t_f=7.0, accel=a_new)
    dt = 1.0 / 60.0
    ticks = [t0 + k * dt for k in range(40)]

    def flown(blend_s: float) -> np.ndarray:
        c = LanderController(profile, config, old)
        before = desired_accel(c, state_at(t0 - dt, pos0 - vel0 * dt, vel0))
        c.switch_path(new, start_s=t0, t_now_s=t0, blend_s=blend_s, path_id=2)
        assert c.path_id == 2
        out = [before]
        for t in ticks:  # the vehicle flies the new path
            tau = t - t0
            pos, vel = pos0 + vel0 * tau + 0.5 * a_new * tau**2, vel0 + a_new * tau
            out.append(desired_accel(c, state_at(t, pos, vel)))
        return np.array(out)

    blended = flown(0.3)
    steps = np.linalg.norm(np.diff(blended, axis=0), axis=1)
    unblended = flown(0.0)
    jump = float(np.linalg.norm(unblended[1] - unblended[0]))
    kp = config.kp_position
    assert jump == pytest.approx(np.linalg.norm([kp * 0.5 - 0.2, 0.0, 0.1]), rel=0.05)
    # at the switch tick the old path's law (the vehicle moved one tick along it)
    assert steps[0] < 0.02 * jump
    assert steps.max() < 0.1 * jump
    # after the blend: the new path's reference (the vehicle is on it: the PD is zero up to the
    # linear interpolation between nodes 1/15 s apart, |a| h^2 / 8 = 6e-5 m, times K_p)
    np.testing.assert_allclose(blended[-1], a_new, atol=3.0 * kp * 6e-5)


def test_path_reference_runs_on_the_episode_clock_from_its_start():
    path = straight_path([0.0, 0.0, 50.0], [1.0, 0.0, 0.0], t_f=4.0, n=61)
    from lander_control.config import ReferenceMode

    ref = PathReference(path, ReferenceMode.TIME, start_s=6.0)
    point = ref.lookup(np.zeros(3), 7.0)
    assert point.t_ref_s == pytest.approx(1.0)
    np.testing.assert_allclose(point.pos_world_m, [1.0, 0.0, 50.0])
    assert ref.end_s == pytest.approx(10.0)
    assert ref.lookup(np.zeros(3), 10.5).holding
    blend = BlendedReference(ref, ref, 6.0, 0.5)
    assert blend.weight(6.25) == pytest.approx(0.5) and blend.done(6.5)
    assert math.isclose(blend.end_s, 10.0)
