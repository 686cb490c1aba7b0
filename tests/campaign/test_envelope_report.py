"""The envelope report: the Wilson interval against hand-computed values, the class of a draw,
the counts and the figures."""

from __future__ import annotations

import math
import re

import pytest

from lander_bringup import envelope_report as er
from lander_bringup.jobs import Job

pytestmark = pytest.mark.pure


def test_wilson_interval_by_hand():
    # 8 of 10, z = 1.96: centre (0.8 + 0.19208) / 1.38416 = 0.71683, half 0.22049 (hand)
    lo, hi = er.wilson_interval(8, 10)
    assert lo == pytest.approx(0.49016, abs=1e-4) and hi == pytest.approx(0.94332, abs=1e-4)
    # no success: [0, z^2 / (n + z^2)]; every success: [n / (n + z^2), 1]
    z2 = er.Z_95**2
    assert er.wilson_interval(0, 20) == pytest.approx((0.0, z2 / (20 + z2)))
    assert er.wilson_interval(20, 20) == pytest.approx((20 / (20 + z2), 1.0))
    assert all(math.isnan(v) for v in er.wilson_interval(0, 0))
    with pytest.raises(ValueError, match="successes"):
        er.wilson_interval(11, 10)


def _result(**episode) -> dict:
    row = {"guidance_status": "optimal", "landed": True, "touchdown_speed_m_s": 0.3}
    row.update(episode)
    return {"status": "done", "episodes": [row]}


@pytest.mark.parametrize(
    ("result", "expected"),
    [
        (_result(), er.SOFT),
        (_result(touchdown_speed_m_s=0.5), er.SOFT),  # at most 0.5 m/s
        (_result(touchdown_speed_m_s=0.51), er.HARD),
        (_result(landed=False, outcome="tilt"), er.FAILED),
        # no pinpoint plan: a finding about the release point, even when the vehicle crashed
        (_result(guidance_status="infeasible", landed=False), er.NOT_PLANNABLE),
        (_result(guidance_status="min_landing_error"), er.NOT_PLANNABLE),
        (_result(guidance_status="no_path", landed=False), er.NOT_PLANNABLE),
        ({"status": "lost", "reason": "worker died", "episodes": []}, er.NOT_FLOWN),
        ({"status": "error", "reason": "x", "episodes": []}, er.NOT_FLOWN),
    ],
)
def test_class_of_a_draw(result, expected):
    assert er.classify(result)[0] == expected


def _job(index: int) -> Job:
    draw = {
        "index": index, "release_pos_m": [10.0 * index, 5.0, 50.0],
        "release_vel_m_s": [0.0, 0.0, -1.0], "divert_m": 30.0, "wind": "wind1",
        "dry_mass_scale": 1.0, "thrust_scale": 1.0, "latency": None,
    }  # fmt: skip
    return Job(id=f"d{index}", scenario=f"d{index}.yaml", meta={"draw": draw})


def test_counts_fractions_and_figures(tmp_path):
    jobs = [_job(i) for i in range(6)]
    results = {
        "d0": _result(fuel_used_kg=500.0, fuel_planned_kg=400.0, miss_distance_m=0.1),
        "d1": _result(touchdown_speed_m_s=1.2, fuel_used_kg=450.0, fuel_planned_kg=400.0),
        "d2": _result(landed=False, outcome="tilt", reason="tilted 20 deg"),
        "d3": _result(guidance_status="infeasible", landed=False),
        "d4": {
            "status": "lost",
            "reason": "worker lost 3 time(s)",
            "episodes": [],
            "attempts": 3,
        },  # fmt: skip
        # d5 has no result at all: not flown
    }
    rows = er.draw_rows(jobs, results)
    summary = er.summarise(rows)
    assert summary["counts"] == {
        er.SOFT: 1, er.HARD: 1, er.FAILED: 1, er.NOT_PLANNABLE: 1, er.NOT_FLOWN: 2,
    }  # fmt: skip
    assert summary["plannable"] == 3 and summary["landed"] == 2
    assert summary["landed_interval_95"] == pytest.approx(er.wilson_interval(2, 3))
    assert summary["guidance_statuses"] == {"infeasible": 1, "optimal": 3}
    assert summary["fuel_ratio"]["n"] == 2 and summary["fuel_ratio"]["max"] == 1.25
    assert summary["retried"] == 1
    text = er.markdown(rows, summary, "header")
    assert "tilted 20 deg" in text and "worker lost 3 time(s)" in text
    listed = re.findall(r"^\| (d\d) \|", text, flags=re.M)
    assert listed == ["d2", "d3", "d4", "d5"]  # every draw that did not land, once each
    written = er.figures(rows, [-40.0, -10.0, -1.18], tmp_path, "title")
    assert [p.name for p in written] == ["envelope_map.png", "envelope_histograms.png"]
    assert all(p.stat().st_size > 10_000 for p in written)
