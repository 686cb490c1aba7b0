"""Attitude reference from the commanded thrust: the lower thrusters' axis follows the force.

The lower thrusters push along body +Z. Aligning body +Z with the force the position loop
commands lets the main thrust do the lateral work, so the upper thrusters (horizontal, above the
centre of mass) only trim; an upright vehicle has to make every lateral newton with them, paying
for it separately from the lift and with a pitching torque.

The reference attitude is ``q_ref = exp(rho) q_yaw`` (world frame, Hamilton products):

* ``q_yaw`` is the yaw of the vehicle when the reference was reset (its twist about world +Z),
  held for the whole episode;
* ``rho`` is a tilt: a rotation vector with no vertical component (axis horizontal, angle = the
  tilt of body +Z from world +Z). It is the state of a critically damped second-order reference
  model driven by the tilt of the commanded force direction::

      rho_cmd  = tilt_vector(F_cmd / |F_cmd|), its angle clipped to max_tilt
      rho_ddot = w^2 (rho_cmd - rho) + 2 w (rho_dot_ff - rho_dot),  |rho_ddot| <= max_accel
      rho_dot  <= max_rate in norm,  |rho| <= max_tilt

  where ``rho_dot_ff`` is the rate of ``rho_cmd`` when the force's rate of change is known (the
  plan's: its thrust acceleration is piecewise linear), so a steadily turning force is followed
  without the lag ``2 rho_dot / w`` a model driven by the position alone would keep; zero when
  the command sits on the tilt limit or no rate is given.

  integrated by semi-implicit Euler over the controller's ``dt_s``. The model gives the reference
  a bounded rate and angular acceleration, which the attitude PD takes as feedforward: the world
  angular velocity of ``q_ref`` is ``omega = J_l(rho) rho_dot`` and its angular acceleration
  ``J_l(rho) rho_ddot + (d/dt J_l(rho)) rho_dot``, with ``J_l`` the left Jacobian of SO(3).

A force pointing below the horizon (asking the thrusters to pull down) keeps its horizontal
direction at the tilt limit; a force with no horizontal part gives zero tilt.

Pure: numpy only, time is an argument.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lander_core import rotations

_E_Z = np.array([0.0, 0.0, 1.0])
#: Below this angle (rad) the Jacobian coefficients use their series expansions.
_SMALL_ANGLE_RAD = 1e-4
#: A force whose horizontal part is below this fraction of its norm has no tilt direction.
_VERTICAL_FRACTION = 1e-12


@dataclass(frozen=True)
class AttitudeLimits:
    """Limits and bandwidth of the reference model (SI: rad, rad/s, rad/s^2)."""

    max_tilt_rad: float
    max_rate_rad_s: float
    max_accel_rad_s2: float
    bandwidth_rad_s: float  # natural frequency w of the critically damped model

    def __post_init__(self) -> None:
        if not 0.0 < self.max_tilt_rad < 0.5 * math.pi:
            raise ValueError(f"max_tilt_rad: must be in (0, pi/2), got {self.max_tilt_rad!r}")
        for key in ("max_rate_rad_s", "max_accel_rad_s2", "bandwidth_rad_s"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{key}: must be > 0, got {value!r}")


@dataclass(frozen=True)
class AttitudeTarget:
    """The attitude reference of one tick (world frame)."""

    q_world_body: np.ndarray  # (4,) x, y, z, w
    omega_world_rad_s: np.ndarray  # (3,) angular velocity of the reference
    ang_accel_world_rad_s2: np.ndarray  # (3,) its angular acceleration
    tilt_rad: float  # tilt of the reference's body +Z from world +Z
    commanded_tilt_rad: float  # tilt of the commanded force, before any limit


def tilt_vector(direction_world: np.ndarray) -> np.ndarray:
    """The horizontal rotation vector that turns world +Z into ``direction_world`` (any length).

    Angle ``atan2(|d_xy|, d_z)`` (in [0, pi]) about the axis ``(-d_y, d_x, 0) / |d_xy|``; zero
    for a vertical direction (up or down).
    """
    d = np.asarray(direction_world, dtype=float)
    horizontal = math.hypot(float(d[0]), float(d[1]))
    if horizontal <= _VERTICAL_FRACTION * float(np.linalg.norm(d)) or horizontal == 0.0:
        return np.zeros(3)
    angle = math.atan2(horizontal, float(d[2]))
    return (angle / horizontal) * np.array([-float(d[1]), float(d[0]), 0.0])


def tilt_rate(force_world_n: np.ndarray, force_rate_world_n_s: np.ndarray) -> np.ndarray:
    """``d/dt tilt_vector(F)`` for a force changing at ``F_dot`` (central difference over a
    step that moves the force by a millionth of its norm)."""
    force = np.asarray(force_world_n, dtype=float)
    rate = np.asarray(force_rate_world_n_s, dtype=float)
    speed = float(np.linalg.norm(rate))
    if speed == 0.0:
        return np.zeros(3)
    h = 1e-6 * float(np.linalg.norm(force)) / speed
    return (tilt_vector(force + h * rate) - tilt_vector(force - h * rate)) / (2.0 * h)


def clip_norm(vector: np.ndarray, limit: float) -> np.ndarray:
    """``vector`` scaled down to norm ``limit`` if it is longer."""
    norm = float(np.linalg.norm(vector))
    return vector * (limit / norm) if norm > limit else vector


def yaw_of(q_world_body: np.ndarray) -> np.ndarray:
    """The twist of ``q_world_body`` about world +Z (swing-twist decomposition
    ``q = swing twist``, swing about a horizontal axis); identity for a half-turn tilt."""
    q = np.asarray(q_world_body, dtype=float)
    norm = math.hypot(float(q[2]), float(q[3]))
    if norm == 0.0:
        return rotations.IDENTITY.copy()
    return np.array([0.0, 0.0, float(q[2]) / norm, float(q[3]) / norm])


def left_jacobian(rho: np.ndarray) -> np.ndarray:
    """``J_l(rho) = I + a K + b K^2`` with ``K = [rho]x``, ``a = (1 - cos t) / t^2`` and
    ``b = (t - sin t) / t^3`` (t = |rho|): ``omega_world = J_l(rho) rho_dot`` for
    ``R = exp([rho]x)``."""
    a, b, _, _ = _jacobian_coefficients(float(np.linalg.norm(rho)))
    k = _skew(rho)
    return np.eye(3) + a * k + b * (k @ k)


def left_jacobian_rate(rho: np.ndarray, rho_dot: np.ndarray) -> np.ndarray:
    """``d/dt J_l(rho(t))`` for ``rho_dot = d rho / dt``."""
    a, b, da_over_t, db_over_t = _jacobian_coefficients(float(np.linalg.norm(rho)))
    k, k_dot = _skew(rho), _skew(rho_dot)
    t_t_dot = float(rho @ rho_dot)  # t dt/dt
    return (
        da_over_t * t_t_dot * k
        + a * k_dot
        + db_over_t * t_t_dot * (k @ k)
        + b * (k_dot @ k + k @ k_dot)
    )


def _skew(v: np.ndarray) -> np.ndarray:
    x, y, z = (float(c) for c in v)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def _jacobian_coefficients(t: float) -> tuple[float, float, float, float]:
    """a(t), b(t) of :func:`left_jacobian` and a'(t) / t, b'(t) / t."""
    if t < _SMALL_ANGLE_RAD:
        t2 = t * t
        return 0.5 - t2 / 24.0, 1.0 / 6.0 - t2 / 120.0, -1.0 / 12.0, -1.0 / 60.0
    s, c = math.sin(t), math.cos(t)
    a = (1.0 - c) / t**2
    b = (t - s) / t**3
    da = (t * s - 2.0 * (1.0 - c)) / t**3
    db = (t * (1.0 - c) - 3.0 * (t - s)) / t**4
    return a, b, da / t, db / t


class ThrustAttitudeReference:
    """The reference model of the module docstring, one per episode."""

    def __init__(self, limits: AttitudeLimits) -> None:
        self.limits = limits
        self._rho = np.zeros(3)
        self._rho_dot = np.zeros(3)
        self._rho_ddot = np.zeros(3)
        self._q_yaw = rotations.IDENTITY.copy()
        self._started = False

    @property
    def started(self) -> bool:
        return self._started

    def reset(self, q_world_body: np.ndarray | None = None) -> None:
        """Start from the attitude ``q_world_body`` (its tilt, at rest; its yaw is held).
        None: forget the state; the first :meth:`update` starts from its ``q_world_body``."""
        self._rho_dot = np.zeros(3)
        self._rho_ddot = np.zeros(3)
        if q_world_body is None:
            self._rho = np.zeros(3)
            self._q_yaw = rotations.IDENTITY.copy()
            self._started = False
            return
        q = rotations.normalize(np.asarray(q_world_body, dtype=float))
        self._q_yaw = yaw_of(q)
        body_z = rotations.rotate(q, _E_Z)
        self._rho = clip_norm(tilt_vector(body_z), self.limits.max_tilt_rad)
        self._started = True

    def update(
        self,
        force_world_n: np.ndarray,
        dt_s: float,
        q_world_body: np.ndarray | None = None,
        force_rate_world_n_s: np.ndarray | None = None,
    ) -> AttitudeTarget:
        """Advance the model by ``dt_s`` towards the tilt of ``force_world_n``; the reference.

        ``q_world_body`` starts the model on the first call after a reset without attitude.
        ``force_rate_world_n_s``, the force's rate of change, gives the command's tilt rate.
        ``dt_s <= 0`` (the same state again) leaves the model where it is.
        """
        if not self._started:
            self.reset(rotations.IDENTITY if q_world_body is None else q_world_body)
        lim = self.limits
        force = np.asarray(force_world_n, dtype=float)
        raw = tilt_vector(force)
        rho_cmd = clip_norm(raw, lim.max_tilt_rad)
        if dt_s > 0.0:
            w = lim.bandwidth_rad_s
            rate_ff = np.zeros(3)
            if force_rate_world_n_s is not None and float(np.linalg.norm(raw)) < lim.max_tilt_rad:
                rate_ff = clip_norm(tilt_rate(force, force_rate_world_n_s), lim.max_rate_rad_s)
            accel = w * w * (rho_cmd - self._rho) + 2.0 * w * (rate_ff - self._rho_dot)
            accel = clip_norm(accel, lim.max_accel_rad_s2)
            rho_dot = clip_norm(self._rho_dot + accel * dt_s, lim.max_rate_rad_s)
            rho = self._rho + rho_dot * dt_s
            tilt = float(np.linalg.norm(rho))
            if tilt > lim.max_tilt_rad:  # on the limit: stop the outward rate
                rho = rho * (lim.max_tilt_rad / tilt)
                outward = float(rho_dot @ rho) / lim.max_tilt_rad**2
                if outward > 0.0:
                    rho_dot = rho_dot - outward * rho
            self._rho_ddot = (rho_dot - self._rho_dot) / dt_s
            self._rho_dot, self._rho = rho_dot, rho
        return self._target(float(np.linalg.norm(raw)))

    def _target(self, commanded_tilt_rad: float) -> AttitudeTarget:
        rho, rho_dot = self._rho, self._rho_dot
        jac = left_jacobian(rho)
        omega = jac @ rho_dot
        ang_accel = jac @ self._rho_ddot + left_jacobian_rate(rho, rho_dot) @ rho_dot
        q = rotations.multiply(rotations.exp_map(rho), self._q_yaw)
        return AttitudeTarget(
            q_world_body=q,
            omega_world_rad_s=omega,
            ang_accel_world_rad_s2=ang_accel,
            tilt_rad=float(np.linalg.norm(rho)),
            commanded_tilt_rad=commanded_tilt_rad,
        )
