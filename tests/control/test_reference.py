"""Reference point on the guidance path: time-indexed and KD-tree (monotone) lookups."""

from __future__ import annotations

import numpy as np
import pytest
from control_plant import line_path
from numpy.testing import assert_allclose

from lander_control.config import ReferenceMode
from lander_control.reference import PathReference

pytestmark = pytest.mark.pure

START = np.array([40.0, 80.0, 100.0])
END = np.array([-40.0, -10.0, -1.18])


@pytest.fixture()
def path(paper):
    return line_path(paper, START, END, 14.0)


def test_time_mode_hits_nodes_and_interpolates(path, paper) -> None:
    ref = PathReference(path, ReferenceMode.TIME)
    g = paper.gravity_m_s2
    for j in (0, 7, 100, 209):
        p = ref.at_time(path.t_s[j])
        assert p.t_ref_s == path.t_s[j]
        assert_allclose(p.pos_world_m, path.pos_world_m[j], atol=1e-12)
        assert_allclose(p.vel_world_m_s, path.vel_world_m_s[j], atol=1e-12)
        assert_allclose(p.accel_world_m_s2, path.accel_thrust_m_s2[j] + g, atol=1e-12)  # u + g
    t_mid = 0.5 * (path.t_s[50] + path.t_s[51])
    p = ref.lookup(np.zeros(3), t_mid)  # the position is ignored in time mode
    assert_allclose(p.pos_world_m, 0.5 * (path.pos_world_m[50] + path.pos_world_m[51]), atol=1e-12)
    assert not p.holding


def test_the_jerk_is_the_slope_of_the_planned_thrust_on_the_segment(path) -> None:
    ref = PathReference(path, ReferenceMode.TIME)
    t, u = path.t_s, path.accel_thrust_m_s2
    for k in (0, 60, 208):
        slope = (u[k + 1] - u[k]) / (t[k + 1] - t[k])
        for s in (0.0, 0.3, 0.99):
            point = ref.at_time(t[k] + s * (t[k + 1] - t[k]))
            assert_allclose(point.jerk_world_m_s3, slope, rtol=1e-9, atol=1e-12)
    assert_allclose(ref.at_time(path.t_f_s).jerk_world_m_s3, 0.0, atol=0.0)  # holding


def test_after_final_time_the_final_point_is_held(path) -> None:
    ref = PathReference(path, ReferenceMode.TIME)
    for t in (path.t_f_s, path.t_f_s + 0.01, 100.0):
        p = ref.at_time(t)
        assert p.holding and p.t_ref_s == path.t_f_s
        assert_allclose(p.pos_world_m, END, atol=1e-12)
        assert_allclose(p.vel_world_m_s, 0.0, atol=0)
        assert_allclose(p.accel_world_m_s2, 0.0, atol=0)  # hover: F = -m g
    assert ref.at_time(-1.0).t_ref_s == 0.0


@pytest.mark.parametrize("interpolate", [True, False])
def test_kdtree_at_a_node_gives_that_node(path, interpolate) -> None:
    ref = PathReference(path, ReferenceMode.KDTREE, interpolate=interpolate)
    for j in (0, 30, 31, 150):
        p = ref.lookup(path.pos_world_m[j], t_s=0.0)  # the time argument is ignored
        assert p.t_ref_s == pytest.approx(path.t_s[j], abs=1e-12)
        assert ref.node_index == j


def test_kdtree_interpolates_between_nodes_or_snaps(path) -> None:
    j = 80
    a, b = path.pos_world_m[j], path.pos_world_m[j + 1]
    off = np.cross(b - a, [0.0, 0.0, 1.0])
    off *= 0.3 / np.linalg.norm(off)  # 0.3 m beside the path
    pos = a + 0.3 * (b - a) + off
    smooth = PathReference(path, ReferenceMode.KDTREE, interpolate=True).lookup(pos, 0.0)
    assert smooth.t_ref_s == pytest.approx(
        path.t_s[j] + 0.3 * (path.t_s[j + 1] - path.t_s[j]), abs=1e-12
    )
    assert_allclose(smooth.pos_world_m, a + 0.3 * (b - a), atol=1e-12)
    snapped = PathReference(path, ReferenceMode.KDTREE, interpolate=False).lookup(pos, 0.0)
    assert snapped.t_ref_s == path.t_s[j]


@pytest.mark.parametrize("interpolate", [True, False])
def test_kdtree_reference_is_monotone(path, interpolate) -> None:
    ref = PathReference(path, ReferenceMode.KDTREE, interpolate=interpolate)
    rng = np.random.default_rng(3)
    # forward along the path with noise, then back to the start: t_ref never decreases
    forward = path.pos_world_m[::3] + rng.normal(scale=0.5, size=path.pos_world_m[::3].shape)
    backward = path.pos_world_m[::-5]
    t_refs, indices = [], []
    for pos in np.vstack([forward[:40], backward]):
        t_refs.append(ref.lookup(pos, 0.0).t_ref_s)
        indices.append(ref.node_index)
    assert np.all(np.diff(t_refs) >= 0.0)
    assert np.all(np.diff(indices) >= 0)
    assert t_refs[-1] >= path.t_s[3 * 39] - 1.0  # did not go back with the vehicle


def test_kdtree_holds_at_the_last_node(path) -> None:
    ref = PathReference(path, ReferenceMode.KDTREE)
    overshot = END + 0.01 * (END - START) / np.linalg.norm(END - START)  # 1 cm past the end
    p = ref.lookup(overshot, 0.0)
    assert p.holding and p.t_ref_s == path.t_f_s
    assert_allclose(p.vel_world_m_s, 0.0, atol=0)
    # and keeps holding even if the vehicle is pushed back up the path
    assert ref.lookup(path.pos_world_m[100], 0.0).holding


def test_reset_restarts_the_index(path) -> None:
    ref = PathReference(path, ReferenceMode.KDTREE)
    ref.lookup(path.pos_world_m[120], 0.0)
    ref.reset(path)
    assert ref.node_index == 0
    assert ref.lookup(path.pos_world_m[10], 0.0).t_ref_s == pytest.approx(path.t_s[10])


def test_bad_paths_are_refused(path) -> None:
    from dataclasses import replace

    with pytest.raises(ValueError, match="at least 2 nodes"):
        PathReference(
            replace(path, t_s=path.t_s[:1], pos_world_m=path.pos_world_m[:1]), ReferenceMode.TIME
        )
    t = path.t_s.copy()
    t[5] = t[4]
    with pytest.raises(ValueError, match="increase strictly"):
        PathReference(replace(path, t_s=t), ReferenceMode.TIME)


def test_kdtree_holds_the_end_once_the_plan_is_over(path) -> None:
    ref = PathReference(path, ReferenceMode.KDTREE)
    beside = path.pos_world_m[-3] + np.array([0.25, 0.0, 0.0])  # touched down a little beside it
    assert not ref.lookup(beside, path.t_f_s - 0.1).holding
    held = ref.lookup(beside, path.t_f_s)
    assert held.holding and held.t_ref_s == path.t_f_s
    assert_allclose(held.pos_world_m, END, atol=1e-12)
    assert ref.node_index == path.n_nodes - 1


def test_a_series_is_one_lookup_per_state_from_a_fresh_start(path) -> None:
    from lander_control.reference import reference_series

    pos = path.pos_world_m[[10, 5, 40]]  # the second state lies behind the first
    series = reference_series(path, pos, np.array([0.1, 0.2, 0.3]), ReferenceMode.KDTREE)
    assert_allclose(series.t_ref_s, path.t_s[[10, 10, 40]], atol=1e-12)
    assert series.pos_world_m.shape == series.vel_world_m_s.shape == (3, 3)
    assert not series.holding.any()
    timed = reference_series(path, np.zeros((2, 3)), np.array([1.0, 99.0]), ReferenceMode.TIME)
    assert timed.t_ref_s.tolist() == [1.0, path.t_f_s] and timed.holding.tolist() == [False, True]
    with pytest.raises(ValueError, match="3 positions but 2 times"):
        reference_series(path, pos, np.array([0.1, 0.2]), ReferenceMode.KDTREE)
