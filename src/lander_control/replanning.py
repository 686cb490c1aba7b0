"""In-flight re-planning, the controller's side: when to ask, and what to do with the answer.

The controller asks the guidance for a new path from the state it is flying now (the fast
re-solve of :class:`lander_guidance.replan.PathService`) on two triggers, at most once per
``replan_min_interval_s`` and never with a request outstanding:

* the rate: ``replan_hz`` re-plans a second, the first one ``1 / replan_hz`` after release
  (0: no re-planning at all, whatever the error);
* the error: the position error against the reference of the previous tick passes
  ``replan_error_m`` (0: never).

Near the ground it stops (the gate rule, :meth:`ReplanScheduler.gate_closed`): once less than
``replan_gate_margin_s`` is left before the gate of the terminal descent on the path in force
(the landing, without a descent), or once the vehicle is below the gate's height, the last path
and its constant-speed descent fly the rest, so the final approach is predictable.

An answer is used only if it came in time: its path starts at the state it was asked from, and
an answer more than ``replan_deadline_s`` of episode time after that state, a failed answer or a
transport error leaves the path in force and is counted (:class:`ReplanCounts`). A path that is
used takes over blended in over ``replan_blend_s`` (:class:`lander_control.reference.
BlendedReference`), so the commanded thrust has no step at the switch.

Pure: no rclpy, no clock; times are episode times passed in. The control node and the offline
runner both decide through :class:`ReplanScheduler`.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from lander_control.config import ControllerConfig
from lander_core.problem import TerminalDescent


class Trigger(enum.Enum):
    """Why a re-plan was asked for."""

    RATE = "rate"
    ERROR = "error"


class Verdict(enum.Enum):
    """What became of a re-plan's answer."""

    USED = "used"  # the new path took over
    FAILED = "failed"  # no usable path (the guidance said why, or the call failed)
    LATE = "late"  # a path, but past the deadline: not used


@dataclass(frozen=True)
class ReplanSettings:
    """The re-planning parameters of a controller configuration."""

    rate_hz: float = 0.0
    error_m: float = 0.0
    min_interval_s: float = 0.25
    deadline_s: float = 0.25
    blend_s: float = 0.3
    gate_margin_s: float = 1.0

    @classmethod
    def from_config(cls, config: ControllerConfig) -> ReplanSettings:
        return cls(
            rate_hz=config.replan_hz,
            error_m=config.replan_error_m,
            min_interval_s=config.replan_min_interval_s,
            deadline_s=config.replan_deadline_s,
            blend_s=config.replan_blend_s,
            gate_margin_s=config.replan_gate_margin_s,
        )

    @property
    def enabled(self) -> bool:
        return self.rate_hz > 0.0


@dataclass
class ReplanCounts:
    """Re-plans of one episode."""

    sent: int = 0
    used: int = 0  # took over
    failed: int = 0  # failed or refused: the path in force kept
    late: int = 0  # answered after the deadline: the path in force kept

    @property
    def not_used(self) -> int:
        """Re-plans that left the path in force (failed or late): the summary's
        ``replans_failed``."""
        return self.failed + self.late


@dataclass(frozen=True)
class ReplanAsk:
    """A re-plan to send: the state it starts from and what the guidance needs besides."""

    trigger: Trigger
    t_s: float  # episode time of the state
    time_to_go_s: float  # left on the path in force, its descent included
    thrust_accel_m_s2: np.ndarray  # the planned thrust acceleration flown now (u of the path)


class ReplanScheduler:
    """Decides when a controller re-plans and whether an answer is used; one per controller."""

    def __init__(
        self,
        settings: ReplanSettings,
        *,
        target_pos_m: np.ndarray,
        descent: TerminalDescent | None = None,
    ) -> None:
        self.settings = settings
        self.target_z_m = float(np.asarray(target_pos_m, dtype=float)[2])
        self.descent_s = descent.duration_s if descent is not None else 0.0
        self.gate_height_m = descent.gate_height_m if descent is not None else 0.0
        self.counts = ReplanCounts()
        self._last_ask_s = 0.0  # release
        self._pending: ReplanAsk | None = None
        self.gate_passed_s: float = math.nan  # episode time the gate rule first closed

    def reset(self) -> None:
        """A new episode."""
        self.counts = ReplanCounts()
        self._last_ask_s = 0.0
        self._pending = None
        self.gate_passed_s = math.nan

    @property
    def pending(self) -> ReplanAsk | None:
        return self._pending

    def gate_closed(self, t_s: float, path_end_s: float, height_m: float) -> bool:
        """Whether re-planning has stopped for good: less than ``gate_margin_s`` before the
        gate on the path in force (ending at ``path_end_s``), or the vehicle (``height_m``, its
        centre of mass's altitude) below the gate's height above the target."""
        to_gate_s = path_end_s - self.descent_s - t_s
        below = self.gate_height_m > 0.0 and height_m - self.target_z_m <= self.gate_height_m
        closed = to_gate_s < self.settings.gate_margin_s or below
        if closed and math.isnan(self.gate_passed_s):
            self.gate_passed_s = float(t_s)
        return closed or not math.isnan(self.gate_passed_s)

    def due_for(self, controller, state):
        """:meth:`due` for ``state`` flown by ``controller`` (a ``LanderController``): its last
        reference point, gravity and path end."""
        ref = controller.last_detail.reference if controller.last_detail is not None else None
        return self.due(
            state.t_s, state.pos_world_m,
            None if ref is None else ref.pos_world_m,
            None if ref is None else ref.accel_world_m_s2,
            controller.estimator.gravity_m_s2, controller.path_end_s,
        )  # fmt: skip

    def due(
        self,
        t_s: float,
        pos_world_m: np.ndarray,
        reference_pos_m: np.ndarray | None,
        reference_accel_m_s2: np.ndarray | None,
        gravity_m_s2: np.ndarray,
        path_end_s: float,
    ) -> ReplanAsk | None:
        """The re-plan to send at episode time ``t_s`` (None: none now). ``reference_*``: the
        reference of the previous tick (None before the first), the acceleration as
        ``r_ddot_ref = u + g``."""
        s = self.settings
        if not s.enabled or self._pending is not None or reference_pos_m is None:
            return None
        pos = np.asarray(pos_world_m, dtype=float)
        if self.gate_closed(t_s, path_end_s, float(pos[2])):
            return None
        since = t_s - self._last_ask_s
        if since < s.min_interval_s - 1e-9:
            return None
        trigger = None
        if since >= 1.0 / s.rate_hz - 1e-9:
            trigger = Trigger.RATE
        elif s.error_m > 0.0 and float(np.linalg.norm(pos - reference_pos_m)) > s.error_m:
            trigger = Trigger.ERROR
        if trigger is None:
            return None
        accel = np.asarray(reference_accel_m_s2, dtype=float) - np.asarray(gravity_m_s2)
        return ReplanAsk(trigger, float(t_s), float(path_end_s - t_s), accel)

    def sent(self, ask: ReplanAsk) -> None:
        """``ask`` went out (the node's call or the offline runner's solve)."""
        self._pending = ask
        self._last_ask_s = ask.t_s
        self.counts.sent += 1

    def answered(self, t_now_s: float, ok: bool) -> Verdict:
        """The answer to the pending re-plan came at episode time ``t_now_s``; ``ok``: it holds
        a usable path. Counts it and says whether to use it."""
        ask = self._pending
        self._pending = None
        if not ok:
            self.counts.failed += 1
            return Verdict.FAILED
        if ask is not None and t_now_s - ask.t_s > self.settings.deadline_s + 1e-9:
            self.counts.late += 1
            return Verdict.LATE
        self.counts.used += 1
        return Verdict.USED

    def abandon(self) -> None:
        """The pending re-plan will never be answered (a new episode): forget it."""
        self._pending = None
