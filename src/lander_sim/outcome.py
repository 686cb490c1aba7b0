"""The episode judge: when an episode ends, how, and the figures reported with it.

Landed: all four feet in contact, no body contact, tilt under ``episode.max_tilt_deg`` and centre
of mass speed under ``episode.settle_speed_m_s``, the four together held for ``settle_hold_s``
(so the turning point of a bounce does not count), within ``episode.settle_window_s`` of the first
foot contact. Failed, with the reason: the body touches the ground (BODY_CONTACT); tilt over the
limit after touchdown (TILT); the tank runs dry before any foot touches (OUT_OF_PROPELLANT); the
centre of mass leaves ``episode.bounds_m`` (OUT_OF_BOUNDS); ``episode.timeout_s`` passes in flight
(TIMEOUT); the settle window passes without coming to rest (NOT_SETTLED); the first foot contact
comes faster than ``episode.max_touchdown_speed_m_s``, when the scenario sets one (HARD_LANDING,
decided at that contact).

Touchdown is judged like a landing: besides the speed of the centre of mass just before the first
foot contact, its vertical (downward) and horizontal parts and the tilt at that contact are
reported separately, and the largest tilt of the flight before it.

From outside (:meth:`EpisodeJudge.abort`), with the reason given: ABORTED in flight (a reset, a
node of the run stopped, the run interrupted), NOT_FLOWN before release, COMMANDS_LOST when the
simulator has had no command for too long.

The judge is pure: it is fed samples in time order (the plant feeds one per physics step) and
decides once; after the end its result no longer changes.

Whether a plan is flown at all is decided at release, by :func:`release_refusal`: a plan the
guidance did not make (invalid request, infeasible, solver error) never is, and a
minimum-landing-error plan (the target out of reach, the closest reachable point instead) only
when the scenario says so (``episode.fly_min_landing_error``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lander_core.scenario import EpisodeLimits
from lander_core.types import FlightPhase, GuidanceStatus, Outcome

#: The outcomes an episode can be given from outside the judge (:meth:`EpisodeJudge.abort`).
OUTSIDE_OUTCOMES = (Outcome.ABORTED, Outcome.NOT_FLOWN, Outcome.COMMANDS_LOST)


def release_refusal(status: GuidanceStatus, message: str, limits: EpisodeLimits) -> str:
    """Why a vehicle must not be released on a plan of this guidance ``status`` ("" when it
    may be): the reason of a NOT_FLOWN episode, naming the guidance's own ``message``."""
    said = f": {message}" if message and message != status.label else ""
    if status is GuidanceStatus.OPTIMAL:
        return ""
    if status is GuidanceStatus.MIN_LANDING_ERROR:
        if limits.fly_min_landing_error:
            return ""
        return (
            f"guidance {status.label}{said}; the scenario does not fly a plan that misses the "
            "target (episode.fly_min_landing_error: false)"
        )
    return f"guidance {status.label}{said}"


@dataclass(frozen=True)
class EpisodeResult:
    phase: FlightPhase
    outcome: Outcome
    reason: str  # human-readable; empty while running
    t_s: float  # time of the last sample (the end, once ended)
    touchdown_t_s: float  # first foot contact; nan before
    touchdown_speed_m_s: float  # centre of mass speed just before the first foot contact
    touchdown_vertical_speed_m_s: float  # its downward part, -v_z (m/s; nan before)
    touchdown_horizontal_speed_m_s: float  # its horizontal part, |v_xy| (m/s; nan before)
    touchdown_tilt_deg: float  # tilt of body +Z from world +Z at the first foot contact
    miss_horizontal_m: float  # |(r - r_target)_xy| of the centre of mass (settled, once landed)
    miss_3d_m: float  # |r - r_target|
    propellant_used_kg: float
    max_tilt_deg: float  # largest tilt seen since touchdown (0 before)
    max_tilt_in_flight_deg: float = 0.0  # largest tilt from release to the first foot contact

    @property
    def ended(self) -> bool:
        return self.phase is FlightPhase.ENDED

    @property
    def landed(self) -> bool:
        return self.outcome is Outcome.LANDED


class EpisodeJudge:
    def __init__(
        self,
        limits: EpisodeLimits,
        target_pos_world_m: np.ndarray,
        initial_propellant_kg: float,
        *,
        settle_hold_s: float,
    ) -> None:
        self._limits = limits
        self._lo = np.asarray(limits.bounds_min_m, dtype=float)
        self._hi = np.asarray(limits.bounds_max_m, dtype=float)
        self._target = np.asarray(target_pos_world_m, dtype=float)
        self._initial_propellant_kg = float(initial_propellant_kg)
        self._hold_s = float(settle_hold_s)
        self._phase = FlightPhase.FLYING
        self._outcome = Outcome.NONE
        self._reason = ""
        self._t_s = 0.0
        self._touchdown_t_s = math.nan
        self._touchdown_speed = math.nan
        self._touchdown_vertical = math.nan  # -v_z just before the first foot contact
        self._touchdown_horizontal = math.nan  # |v_xy| then
        self._touchdown_tilt_deg = math.nan
        self._max_flight_tilt_deg = 0.0
        self._offset = np.full(3, math.nan)
        self._propellant_kg = self._initial_propellant_kg
        self._max_tilt_deg = 0.0
        self._rest_since_s: float | None = None
        self._last_speed = 0.0  # speed at the previous sample (before a contact impulse)
        self._last_vel = np.zeros(3)  # velocity at the previous sample
        self._result: EpisodeResult | None = None

    @property
    def ended(self) -> bool:
        return self._phase is FlightPhase.ENDED

    @property
    def phase(self) -> FlightPhase:
        return self._phase

    @property
    def result(self) -> EpisodeResult:
        if self._result is None:
            o = self._offset
            self._result = EpisodeResult(
                phase=self._phase, outcome=self._outcome, reason=self._reason, t_s=self._t_s,
                touchdown_t_s=self._touchdown_t_s, touchdown_speed_m_s=self._touchdown_speed,
                touchdown_vertical_speed_m_s=self._touchdown_vertical,
                touchdown_horizontal_speed_m_s=self._touchdown_horizontal,
                touchdown_tilt_deg=self._touchdown_tilt_deg,
                miss_horizontal_m=float(math.hypot(o[0], o[1])),
                miss_3d_m=float(math.sqrt(o @ o)),
                propellant_used_kg=self._initial_propellant_kg - self._propellant_kg,
                max_tilt_deg=self._max_tilt_deg,
                max_tilt_in_flight_deg=self._max_flight_tilt_deg,
            )  # fmt: skip
        return self._result

    def abort(self, t_s: float, reason: str, outcome: Outcome = Outcome.ABORTED) -> EpisodeResult:
        """End a running episode from outside (a reset request, a stopped node, no commands)
        with ``outcome`` (one of :data:`OUTSIDE_OUTCOMES`) and ``reason``; an episode that has
        ended already keeps its result."""
        if outcome not in OUTSIDE_OUTCOMES:
            raise ValueError(f"abort: outcome {outcome.name} is the judge's own")
        if not self.ended:
            self._t_s = t_s
            self._end(outcome, reason)
        return self.result

    def _end(self, outcome: Outcome, reason: str) -> None:
        self._result = None  # the cached result is of the running episode
        self._phase = FlightPhase.ENDED
        self._outcome = outcome
        self._reason = reason

    def update(
        self,
        t_s: float,
        pos_world_m: np.ndarray,
        vel_world_m_s: np.ndarray,
        tilt_deg: float,
        feet_in_contact: tuple[bool, bool, bool, bool],
        body_contact: bool,
        propellant_kg: float,
    ) -> None:
        """Judge one sample: the composite centre of mass, the tilt of body +Z from world +Z,
        the contacts with the ground and the propellant left."""
        if self.ended:
            return
        self._result = None
        lim = self._limits
        self._t_s = t_s
        self._offset = pos_world_m - self._target
        self._propellant_kg = propellant_kg
        speed = math.sqrt(float(vel_world_m_s @ vel_world_m_s))
        approach_speed, self._last_speed = self._last_speed, speed
        approach_vel, self._last_vel = self._last_vel, np.array(vel_world_m_s, dtype=float)

        if np.any(pos_world_m < self._lo) or np.any(pos_world_m > self._hi):
            return self._end(
                Outcome.OUT_OF_BOUNDS,
                f"centre of mass {np.round(pos_world_m, 2).tolist()} left the episode bounds",
            )
        if body_contact:
            return self._end(Outcome.BODY_CONTACT, "the body touched the ground")
        if self._phase is FlightPhase.FLYING:
            self._max_flight_tilt_deg = max(self._max_flight_tilt_deg, tilt_deg)
            if any(feet_in_contact):
                self._phase = FlightPhase.TOUCHDOWN
                self._touchdown_t_s = t_s
                self._touchdown_speed = approach_speed
                self._touchdown_vertical = float(-approach_vel[2])
                self._touchdown_horizontal = math.hypot(approach_vel[0], approach_vel[1])
                self._touchdown_tilt_deg = tilt_deg
                limit = lim.max_touchdown_speed_m_s
                if limit is not None and approach_speed > limit:
                    return self._end(
                        Outcome.HARD_LANDING,
                        f"touchdown at {approach_speed:.2f} m/s, over the limit {limit:g} m/s",
                    )
            elif propellant_kg <= 0.0:
                return self._end(Outcome.OUT_OF_PROPELLANT, "out of propellant in flight")
            elif t_s >= lim.timeout_s - 1e-12:
                return self._end(Outcome.TIMEOUT, f"no touchdown within {lim.timeout_s:g} s")
            else:
                return None
        # TOUCHDOWN: the settle window runs
        self._max_tilt_deg = max(self._max_tilt_deg, tilt_deg)
        if tilt_deg > lim.max_tilt_deg:
            return self._end(Outcome.TILT, f"tilt {tilt_deg:.1f} deg over {lim.max_tilt_deg:g} deg")
        at_rest = all(feet_in_contact) and speed < lim.settle_speed_m_s
        if not at_rest:
            self._rest_since_s = None
        elif self._rest_since_s is None:
            self._rest_since_s = t_s
        if at_rest and t_s - self._rest_since_s >= self._hold_s - 1e-12:
            return self._end(
                Outcome.LANDED,
                f"at rest on four legs {t_s - self._touchdown_t_s:.2f} s after touchdown",
            )
        if t_s - self._touchdown_t_s > lim.settle_window_s + 1e-12:
            return self._end(
                Outcome.NOT_SETTLED, f"not at rest {lim.settle_window_s:g} s after touchdown"
            )
        return None
