"""Plain dataclasses exchanged between the pure cores and converted to and from messages."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from lander_core.validate import ConfigError, shown


class RunMode(enum.Enum):
    """How simulation time is driven (the ``mode`` of the simulator, controller and bringup)."""

    REALTIME = "realtime"  # the simulator steps on a wall-clock timer at its publish rate
    FAST = "fast"  # the same in simulation time on /clock, at a time factor of real time
    LOCKSTEP = "lockstep"  # the simulator steps only once the command for its last state arrived

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """The values, as a command line or a parameter file spells them."""
        return tuple(m.value for m in cls)

    @classmethod
    def parse(cls, value: object, where: str) -> RunMode:
        """The mode a parameter names; :class:`ConfigError` naming ``where`` otherwise."""
        try:
            return cls(value)
        except ValueError:
            raise ConfigError(
                f"{where}: must be one of {', '.join(cls.names())}, got {shown(value)}"
            ) from None


class FlightPhase(enum.IntEnum):
    """Phase of an episode, as carried by ``LanderState.phase`` and ``EpisodeStatus.phase``."""

    IDLE = 0  # no episode running
    WAITING = 1  # vehicle held at r_0, waiting for the controller
    FLYING = 2
    TOUCHDOWN = 3  # first foot contact; settle window running
    ENDED = 4


class Outcome(enum.IntEnum):
    """Outcome of an episode."""

    NONE = 0  # still running
    LANDED = 1
    BODY_CONTACT = 2
    TILT = 3
    OUT_OF_PROPELLANT = 4
    OUT_OF_BOUNDS = 5
    TIMEOUT = 6
    NOT_SETTLED = 7  # touched down but never came to rest within the settle window
    ABORTED = 8  # ended from outside in flight (a reset, a node of the run stopped, interrupted)
    HARD_LANDING = 9  # first foot contact faster than episode.max_touchdown_speed_m_s
    NOT_FLOWN = 10  # ended before release: no plan the scenario flies, or a node stopped
    COMMANDS_LOST = 11  # in flight, no command arrived for the simulator's command_loss_s

    @property
    def label(self) -> str:
        return self.name.lower()


class GuidanceStatus(enum.IntEnum):
    """Status of a guidance solve, as carried by ``PlanPath`` responses and ``GuidancePath``."""

    OPTIMAL = 0  # pinpoint landing, minimum propellant
    MIN_LANDING_ERROR = 1  # pinpoint landing impossible: closest reachable landing point
    INFEASIBLE = 2  # no landing at all (e.g. not enough thrust to stop)
    INVALID_REQUEST = 3  # bad input (NaN, non-positive mass, ...)
    ERROR = 4  # solver failure or internal error

    @property
    def label(self) -> str:
        return self.name.lower()


@dataclass(frozen=True)
class VehicleState:
    """Navigation feedback of the plant (paper a.1-a.3) plus bookkeeping, world frame, Z up."""

    t_s: float  # simulation time since episode start
    tick: int  # simulator tick counter (paper e.1, simCnt)
    pos_world_m: np.ndarray  # (3,) composite centre of mass position
    vel_world_m_s: np.ndarray  # (3,) centre of mass velocity
    q_world_body: np.ndarray  # (4,) x, y, z, w
    omega_world_rad_s: np.ndarray  # (3,) angular velocity in the world frame
    mass_kg: float  # total mass (dry + propellant)
    com_body_m: np.ndarray  # (3,) true composite centre of mass in the body frame (from O_b)
    foot_contacts: tuple[bool, bool, bool, bool] = (False, False, False, False)
    phase: FlightPhase = FlightPhase.FLYING


@dataclass(frozen=True)
class ThrustCommand:
    """Eight thrusts (N) requested by the controller, or applied by the plant."""

    upper_n: np.ndarray  # (4,) upper thrusters, along zeta_i
    lower_n: np.ndarray  # (4,) lower thrusters, along xi_i
    tick: int = 0  # controller tick counter (paper e.2, ctrlCnt); plant tick when applied
    state_tick: int = 0  # simulator tick of the state the command was computed from
    residual_q_n: float = 0.0  # allocation residual |Q| of paper eq. 31, N
    t_ref_s: float = 0.0  # reference time on the guidance path used for this command
    t_s: float = 0.0  # time stamp (simulation time)
    #: attitude reference q_ref (x, y, z, w; world <- body) the command was computed for:
    #: upright for the paper's GNC, body +Z along the commanded force for the improved one
    attitude_ref: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))

    @property
    def all_n(self) -> np.ndarray:
        """The eight thrusts as one (8,) array, upper first."""
        return np.concatenate([self.upper_n, self.lower_n])


@dataclass(frozen=True)
class GuidancePath:
    """A planned centre-of-mass path, sampled at the guidance nodes (world frame).

    ``accel_thrust_m_s2`` is u = F/m (paper eq. 14: r_ddot = u + g). ``sigma_m_s2`` is the slack of
    the lossless convexification (||u|| <= sigma). ``mass_kg`` is exp(eta).
    """

    t_s: np.ndarray  # (N,) node times, t_s[0] = 0, t_s[-1] = t_f
    pos_world_m: np.ndarray  # (N, 3)
    vel_world_m_s: np.ndarray  # (N, 3)
    accel_thrust_m_s2: np.ndarray  # (N, 3)
    mass_kg: np.ndarray  # (N,)
    sigma_m_s2: np.ndarray  # (N,)
    status: GuidanceStatus = GuidanceStatus.OPTIMAL
    fuel_kg: float = 0.0  # planned propellant, mass_kg[0] - mass_kg[-1]
    message: str = ""
    gravity_m_s2: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, -9.81]))

    @property
    def t_f_s(self) -> float:
        return float(self.t_s[-1])

    @property
    def n_nodes(self) -> int:
        return int(self.t_s.shape[0])
