"""Delay compensation: act on the state the command will meet, not on the state it came from.

A command computed from the state of simulator tick s is flown over the step from tick s + a,
a being its command age (``lander_analysis.timing``): 0 in lockstep, 0 or 1 in realtime, more on
a loaded machine or under an injected latency. The standard compensation (a Smith predictor for
the double integrator the controller takes the vehicle for) predicts the state forward by the
expected age before computing the command, with the accelerations of the commands already in
flight: the steps s, ..., s + a - 1 fly the commands computed a ticks before each of them, so
step by step, with each step's commanded acceleration a_j (world) and angular acceleration beta_j
(world, from the desired q_ddot by the corrected eq. 29) held over dt:

    r     <- r + v dt + a_j dt^2 / 2          omega <- omega + beta_j dt
    v     <- v + a_j dt                       q     <- exp(omega dt + beta_j dt^2 / 2) q

with dt the simulator's tick period. The commanded accelerations are not quite what the vehicle
does (wind, the allocation's residual, the estimator's inertia and centre of mass): the mean
difference between the measured ones (from consecutive states) and those of the commands flown,
over the last ``delay_window_ticks`` steps, is added to every step, as a model-mismatch
correction of the predictor; without it the prediction is biased by half that difference times
tau squared and the vehicle drifts from the path by centimetres to decimetres. Holding only the
last commanded acceleration over the whole delay instead feeds the controller's last output back
into its next one with a loop gain of about K_p tau^2 / 2 + K_d tau, which passes 1 near
tau = 0.19 s (11 ticks) with the paper's gains: the prediction itself then diverges. The
expected age is the median of the ages the
controller's own recent commands were flown with, as the simulator reports them
(``AppliedThrust.command_tick``): :class:`AgeEstimator`. The predicted state keeps the tick of the
state it came from, so the command still names the state it was computed from.

Off by default (``delay_compensation`` in ``config/nodes/control.yaml``) and never part of the
paper's controller.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from lander_core import rotations
from lander_core.types import VehicleState

#: One step of a prediction: the world-frame linear and angular accelerations held over it.
Step = tuple[np.ndarray, np.ndarray]


def predict_state(state: VehicleState, steps: Sequence[Step], dt_s: float) -> VehicleState:
    """``state`` propagated over ``len(steps)`` steps of ``dt_s``, each holding its (linear,
    angular) acceleration, world frame (exact for a rigid body's centre of mass and, per step,
    for a rotation whose rate changes linearly); time advanced, tick kept."""
    if not steps or dt_s <= 0.0:
        return state
    pos, vel = state.pos_world_m.copy(), state.vel_world_m_s.copy()
    q, omega = state.q_world_body.copy(), state.omega_world_rad_s.copy()
    for accel, beta in steps:
        pos = pos + vel * dt_s + 0.5 * accel * dt_s * dt_s
        vel = vel + accel * dt_s
        turn = omega * dt_s + 0.5 * beta * dt_s * dt_s
        omega = omega + beta * dt_s
        q = rotations.normalize(rotations.multiply(rotations.exp_map(turn), q))
    return replace(
        state,
        t_s=state.t_s + dt_s * len(steps),
        pos_world_m=pos,
        vel_world_m_s=vel,
        q_world_body=q,
        omega_world_rad_s=omega,
    )


def angular_acceleration_of(
    q_world_body: np.ndarray, omega_world_rad_s: np.ndarray, q_ddot: np.ndarray
) -> np.ndarray:
    """The world-frame angular acceleration a desired ``q_ddot`` stands for (corrected eq. 29)."""
    q_dot = rotations.derivative(q_world_body, omega_world_rad_s)
    return rotations.angular_acceleration(q_world_body, q_dot, q_ddot)


def _finite(state: VehicleState) -> bool:
    values = (state.pos_world_m, state.vel_world_m_s, state.q_world_body, state.omega_world_rad_s)
    return all(np.all(np.isfinite(v)) for v in values)


class AgeEstimator:
    """The expected command age: the median over the last ``window`` ages flown, and the
    simulator's tick period, learned from the states' (tick, t_s)."""

    def __init__(self, window: int) -> None:
        self._ages: deque[int] = deque(maxlen=int(window))
        self._state_ticks: dict[int, int] = {}  # own command tick -> state tick
        self._last_state: tuple[int, float] | None = None
        self.tick_s = math.nan

    @property
    def window(self) -> int:
        return int(self._ages.maxlen)

    def reset(self) -> None:
        """A new episode: the controller's tick counter starts again."""
        self._state_ticks.clear()
        self._last_state = None

    def command_sent(self, command_tick: int, state_tick: int) -> None:
        self._state_ticks[int(command_tick)] = int(state_tick)
        if len(self._state_ticks) > 8 * self._ages.maxlen + 64:
            for key in sorted(self._state_ticks)[: len(self._state_ticks) // 2]:
                del self._state_ticks[key]

    def state_seen(self, tick: int, t_s: float) -> None:
        last = self._last_state
        if last is not None and tick > last[0] and t_s > last[1]:
            self.tick_s = (t_s - last[1]) / (tick - last[0])
        self._last_state = (int(tick), float(t_s))

    def applied(self, step_tick: int, command_tick: int) -> None:
        """The simulator flew our command ``command_tick`` over the step from ``step_tick``."""
        state_tick = self._state_ticks.get(int(command_tick))
        if state_tick is not None and step_tick >= state_tick:
            self._ages.append(int(step_tick) - state_tick)

    @property
    def age_ticks(self) -> float:
        """The median age of the window (0 before any age was seen)."""
        return float(np.median(self._ages)) if self._ages else 0.0

    @property
    def delay_s(self) -> float:
        """The expected age as time (0 while the tick period is unknown)."""
        return self.age_ticks * self.tick_s if math.isfinite(self.tick_s) else 0.0


class DelayCompensator:
    """The controller's side of delay compensation (see the module docstring): the ages its
    commands are flown with, the accelerations of the commands in flight, how far the vehicle's
    measured accelerations differ from them, and the prediction."""

    def __init__(self, window: int) -> None:
        self.ages = AgeEstimator(window)
        self._in_flight: dict[int, Step] = {}  # state tick -> the latest command's accelerations
        self._by_command: dict[int, Step] = {}  # command tick -> its accelerations
        self._flown: dict[int, Step] = {}  # step tick -> the accelerations flown over it
        self._states: dict[int, VehicleState] = {}  # the latest states, by tick
        self._mismatch: deque[Step] = deque(maxlen=int(window))

    def reset(self) -> None:
        self.ages.reset()
        for table in (self._in_flight, self._by_command, self._flown, self._states):
            table.clear()
        self._mismatch.clear()

    @property
    def mismatch(self) -> Step:
        """The mean of measured minus commanded (linear, angular) accelerations over the window."""
        if not self._mismatch:
            return np.zeros(3), np.zeros(3)
        return (
            np.mean([m[0] for m in self._mismatch], axis=0),
            np.mean([m[1] for m in self._mismatch], axis=0),
        )

    def state_seen(self, state: VehicleState) -> None:
        self.ages.state_seen(state.tick, state.t_s)
        self._states[int(state.tick)] = state
        self._measure(int(state.tick) - 1)
        _prune(self._states, 4)

    def command_sent(self, command_tick: int, state: VehicleState, detail) -> None:
        """A command computed from ``state`` (the predicted one) with the tick's ``detail``
        (``LanderController.last_detail``; None for an all-off command: zero thrust)."""
        self.ages.command_sent(command_tick, state.tick)
        if detail is None:
            return
        beta = angular_acceleration_of(
            state.q_world_body, state.omega_world_rad_s, detail.q_ddot_des
        )
        step = (np.asarray(detail.accel_des_world_m_s2, dtype=float), beta)
        self._in_flight[int(state.tick)] = step
        self._by_command[int(command_tick)] = step
        keep = 4 * self.ages.window + 16
        _prune(self._in_flight, keep)
        _prune(self._by_command, keep)

    def applied(self, step_tick: int, command_tick: int) -> None:
        self.ages.applied(step_tick, command_tick)
        step = self._by_command.get(int(command_tick))
        if step is not None:
            self._flown[int(step_tick)] = step
            self._measure(int(step_tick))
            _prune(self._flown, 4)

    def _measure(self, step_tick: int) -> None:
        """The mismatch over the step from ``step_tick`` once its two states and its command
        are known (they arrive in any order)."""
        before, after = self._states.get(step_tick), self._states.get(step_tick + 1)
        flown = self._flown.pop(step_tick, None) if before and after else None
        dt_s = after.t_s - before.t_s if flown is not None else 0.0
        if flown is None or dt_s <= 0.0 or any(after.foot_contacts):
            return  # on the ground the legs push: no disturbance the flight would keep meeting
        accel = (after.vel_world_m_s - before.vel_world_m_s) / dt_s
        beta = (after.omega_world_rad_s - before.omega_world_rad_s) / dt_s
        if np.all(np.isfinite(accel)) and np.all(np.isfinite(beta)):
            self._mismatch.append((accel - flown[0], beta - flown[1]))

    def predicted(self, state: VehicleState) -> VehicleState:
        """``state`` (of tick s) carried to tick s + a, a the expected age (rounded to ticks):
        step s + j flies the latest command computed from a state at or before s + j - a, the
        rule commands of a constant age a are flown by (``lander_core.latency.DelayLine``),
        its accelerations corrected by the measured mismatch."""
        age = int(round(self.ages.age_ticks))
        dt_s = self.ages.tick_s
        if age <= 0 or not math.isfinite(dt_s) or not self._in_flight or not _finite(state):
            return state
        ticks = sorted(self._in_flight)
        d_accel, d_beta = self.mismatch
        steps = []
        for j in range(age):
            wanted = state.tick + j - age
            older = [t for t in ticks if t <= wanted]
            accel, beta = self._in_flight[older[-1] if older else ticks[0]]
            steps.append((accel + d_accel, beta + d_beta))
        return predict_state(state, steps, dt_s)


def _prune(table: dict[int, object], keep: int) -> None:
    """Drop the oldest keys of ``table`` once it holds more than twice ``keep``."""
    if len(table) > 2 * keep:
        for key in sorted(table)[: len(table) - keep]:
            del table[key]
