"""The reference point ``r_ref(t_ref)`` on a guidance path (paper section 4.2).

Two ways to pick ``t_ref``:

* ``kdtree`` (the paper's): a KD-tree over the planned positions finds the node nearest to the
  vehicle; the node index never goes back, so ``t_ref`` is monotone. With interpolation on (the
  default) the vehicle's position is projected onto the two path segments that meet at that node
  and ``t_ref`` is the time of the projection, so the reference moves continuously instead of in
  node steps. The nodes are 1/15 s apart, about a metre at the descent speeds of the paper's
  scenarios; snapping to them makes a sawtooth along-track error of up to half a node spacing,
  which the position PD would turn into acceleration steps of ``K_p`` times that.
* ``time``: ``t_ref`` is the episode time, clamped to ``[0, t_f]``.

The KD-tree reference waits for the vehicle: only the feedforward (planned velocity and
acceleration at the vehicle's own place on the path) moves it along. A path that starts at rest
with zero planned acceleration (a minimum-jerk law) therefore never starts; fuel-optimal paths
always open with a finite thrust, so they do.

Between nodes the path is interpolated linearly in time (positions, velocities and planned thrust
accelerations). Once the reference reaches the end of the path (``time``: ``t_ref >= t_f``;
``kdtree``: the nearest node is the last one) it holds the final point with zero velocity and the
hover feedforward ``r_ddot_ref = 0``. The KD-tree mode also holds once the episode time passes
``t_f``: a vehicle that touches down a little beside the path's last nodes would otherwise keep a
reference short of the end, which waits for it with the planned final deceleration.

This module is the one home of the rule: the controller looks its reference up here once per
tick, and the analysis (:func:`lander_analysis.metrics.kdtree_reference`) replays the recorded
states through :func:`reference_series`, so a reported KD-tree error is measured against the
very reference the controller tracked.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from lander_control.config import ReferenceMode
from lander_core.types import GuidancePath


@dataclass(frozen=True)
class ReferencePoint:
    """The reference the PD controllers track at one tick (world frame)."""

    t_ref_s: float
    pos_world_m: np.ndarray  # r_ref
    vel_world_m_s: np.ndarray  # r_dot_ref
    accel_world_m_s2: np.ndarray  # r_ddot_ref = u + g (zero when holding)
    holding: bool  # past the end of the path: final point held
    #: d/dt of r_ddot_ref along the path: the slope of the planned thrust acceleration on the
    #: segment (first-order hold), zero when holding
    jerk_world_m_s3: np.ndarray = field(default_factory=lambda: np.zeros(3))


class PathReference:
    """Looks up the reference point on one guidance path; keeps the monotone KD-tree index.

    ``start_s``: the episode time of the path's ``t_s[0]`` (0 for the release plan; a re-plan
    starts in flight). Lookups take episode times; ``ReferencePoint.t_ref_s`` is on the path's
    own clock.
    """

    def __init__(
        self,
        path: GuidancePath,
        mode: ReferenceMode,
        *,
        interpolate: bool = True,
        start_s: float = 0.0,
    ):
        self.mode = mode
        self.interpolate = interpolate
        self.start_s = float(start_s)
        self.reset(path)

    def reset(self, path: GuidancePath) -> None:
        t = np.asarray(path.t_s, dtype=float)
        pos = np.asarray(path.pos_world_m, dtype=float)
        if t.ndim != 1 or t.shape[0] < 2:
            raise ValueError(f"guidance path needs at least 2 nodes, got {t.shape}")
        if pos.shape != (t.shape[0], 3):
            raise ValueError(f"guidance path positions must be ({t.shape[0]}, 3), got {pos.shape}")
        if np.any(np.diff(t) <= 0.0):
            raise ValueError("guidance path node times must increase strictly")
        self._t = t
        self._pos = pos
        self._vel = np.asarray(path.vel_world_m_s, dtype=float)
        gravity = np.asarray(path.gravity_m_s2, dtype=float)
        # r_ddot_ref = u + g at every node (eq. 14), precomputed once
        self._acc = np.asarray(path.accel_thrust_m_s2, dtype=float) + gravity
        self._last = t.shape[0] - 1
        self._tree = cKDTree(pos) if self.mode is ReferenceMode.KDTREE else None
        self._index = 0
        self._t_ref = 0.0
        self._final = ReferencePoint(
            t_ref_s=float(t[-1]),
            pos_world_m=pos[-1].copy(),
            vel_world_m_s=np.zeros(3),
            accel_world_m_s2=np.zeros(3),
            holding=True,
        )

    @property
    def t_f_s(self) -> float:
        return float(self._t[-1])

    @property
    def end_s(self) -> float:
        """Episode time of the path's end."""
        return self.start_s + float(self._t[-1])

    @property
    def node_index(self) -> int:
        """The KD-tree mode's current (monotone) node index."""
        return self._index

    def lookup(self, pos_world_m: np.ndarray, t_s: float) -> ReferencePoint:
        """The reference for a vehicle at ``pos_world_m`` at episode time ``t_s``."""
        t_s = float(t_s) - self.start_s
        if self.mode is ReferenceMode.TIME:
            return self.at_time(t_s)
        if t_s >= self._t[-1]:  # the plan is over: hold its end whatever the nearest node is
            self._index, self._t_ref = self._last, float(self._t[-1])
            return self._final
        return self._lookup_kdtree(np.asarray(pos_world_m, dtype=float))

    def at_time(self, t_ref_s: float) -> ReferencePoint:
        """The path interpolated at ``t_ref_s``, or the held final point from ``t_f`` on."""
        if t_ref_s >= self._t[-1]:
            return self._final
        t_ref_s = max(float(t_ref_s), 0.0)
        k = int(np.searchsorted(self._t, t_ref_s, side="right")) - 1
        k = min(max(k, 0), self._last - 1)
        s = (t_ref_s - self._t[k]) / (self._t[k + 1] - self._t[k])
        return self._on_segment(k, s, t_ref_s)

    def _lookup_kdtree(self, pos: np.ndarray) -> ReferencePoint:
        _, nearest = self._tree.query(pos)
        j = max(int(nearest), self._index)
        self._index = j
        if j == self._last:
            self._t_ref = self._t[-1]
            return self._final
        if not self.interpolate:
            self._t_ref = max(self._t_ref, float(self._t[j]))
            return self.at_time(self._t_ref)
        k, s = self._project(pos, j)
        t_ref = self._t[k] + s * (self._t[k + 1] - self._t[k])
        if t_ref < self._t_ref:  # never go back
            return self.at_time(self._t_ref)
        self._t_ref = float(t_ref)
        return self._on_segment(k, s, self._t_ref)

    def _project(self, pos: np.ndarray, j: int) -> tuple[int, float]:
        """Closest point to ``pos`` on the segments (j-1, j) and (j, j+1): (segment, fraction)."""
        best = (j, 0.0)
        best_d2 = np.inf
        for k in (j - 1, j):
            if k < 0 or k >= self._last:
                continue
            a = self._pos[k]
            ab = self._pos[k + 1] - a
            ab2 = float(ab @ ab)
            s = 0.0 if ab2 == 0.0 else min(max(float((pos - a) @ ab) / ab2, 0.0), 1.0)
            d = pos - a - s * ab
            d2 = float(d @ d)
            if d2 < best_d2:
                best, best_d2 = (k, s), d2
        return best

    def _on_segment(self, k: int, s: float, t_ref_s: float) -> ReferencePoint:
        d_acc = self._acc[k + 1] - self._acc[k]
        return ReferencePoint(
            t_ref_s=float(t_ref_s),
            pos_world_m=self._pos[k] + s * (self._pos[k + 1] - self._pos[k]),
            vel_world_m_s=self._vel[k] + s * (self._vel[k + 1] - self._vel[k]),
            accel_world_m_s2=self._acc[k] + s * d_acc,
            holding=False,
            jerk_world_m_s3=d_acc / (self._t[k + 1] - self._t[k]),
        )


class BlendedReference:
    """A new path taking over from the one in force: over ``[t0_s, t0_s + blend_s]`` (episode
    time) the reference moves linearly from the old path's point to the new one's (positions,
    velocities, accelerations and jerks alike, weight ``w = (t - t0) / blend_s``), so at ``t0``
    the reference, and with it the commanded thrust, is the old path's: no step at the switch.
    From ``t0 + blend_s`` on it is the new path's."""

    def __init__(self, old, new: PathReference, t0_s: float, blend_s: float) -> None:
        self.old, self.new = old, new
        self.t0_s, self.blend_s = float(t0_s), max(float(blend_s), 0.0)

    @property
    def mode(self) -> ReferenceMode:
        return self.new.mode

    @property
    def start_s(self) -> float:
        return self.new.start_s

    @property
    def end_s(self) -> float:
        return self.new.end_s

    @property
    def t_f_s(self) -> float:
        return self.new.t_f_s

    def done(self, t_s: float) -> bool:
        """Whether the blend is over at episode time ``t_s``."""
        return t_s >= self.t0_s + self.blend_s

    def weight(self, t_s: float) -> float:
        if self.blend_s <= 0.0:
            return 1.0
        return min(max((float(t_s) - self.t0_s) / self.blend_s, 0.0), 1.0)

    def lookup(self, pos_world_m: np.ndarray, t_s: float) -> ReferencePoint:
        b = self.new.lookup(pos_world_m, t_s)
        w = self.weight(t_s)
        if w >= 1.0:
            return b
        a = self.old.lookup(pos_world_m, t_s)
        return ReferencePoint(
            t_ref_s=b.t_ref_s,
            pos_world_m=(1.0 - w) * a.pos_world_m + w * b.pos_world_m,
            vel_world_m_s=(1.0 - w) * a.vel_world_m_s + w * b.vel_world_m_s,
            accel_world_m_s2=(1.0 - w) * a.accel_world_m_s2 + w * b.accel_world_m_s2,
            holding=a.holding and b.holding,
            jerk_world_m_s3=(1.0 - w) * a.jerk_world_m_s3 + w * b.jerk_world_m_s3,
        )


@dataclass(frozen=True)
class ReferenceSeries:
    """The reference points of a sequence of states, one row per state (world frame)."""

    t_ref_s: np.ndarray  # (N,)
    pos_world_m: np.ndarray  # (N, 3)
    vel_world_m_s: np.ndarray  # (N, 3)
    accel_world_m_s2: np.ndarray  # (N, 3)
    holding: np.ndarray  # (N,) bool


def reference_series(
    path: GuidancePath,
    pos_world_m: np.ndarray,
    t_s: np.ndarray,
    mode: ReferenceMode,
    *,
    interpolate: bool = True,
) -> ReferenceSeries:
    """The references a :class:`PathReference` on ``path`` gives to these states, looked up one
    after the other from a fresh start, as the controller does once per tick of an episode.

    ``pos_world_m`` is (N, 3), ``t_s`` (N,) episode times, both in the order the states came.
    """
    pos = np.asarray(pos_world_m, dtype=float).reshape(-1, 3)
    t = np.asarray(t_s, dtype=float).reshape(-1)
    if t.shape[0] != pos.shape[0]:
        raise ValueError(f"reference_series: {pos.shape[0]} positions but {t.shape[0]} times")
    ref = PathReference(path, mode, interpolate=interpolate)
    points = [ref.lookup(p, float(ti)) for p, ti in zip(pos, t, strict=True)]
    return ReferenceSeries(
        t_ref_s=np.array([p.t_ref_s for p in points], dtype=float),
        pos_world_m=np.array([p.pos_world_m for p in points], dtype=float).reshape(-1, 3),
        vel_world_m_s=np.array([p.vel_world_m_s for p in points], dtype=float).reshape(-1, 3),
        accel_world_m_s2=np.array([p.accel_world_m_s2 for p in points], dtype=float).reshape(-1, 3),
        holding=np.array([p.holding for p in points], dtype=bool),
    )
