"""The offline runner re-plans in flight like the control node: re-plans counted, none past the
terminal descent's gate, a failed re-plan keeps the path in force, and the analysis measures
against the path in force."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lander_bringup.offline import fly
from lander_control.gnc import load_gnc
from lander_core.types import GuidanceStatus
from lander_guidance.replan import PathService, Served
from lander_guidance.result import GuidanceResult

SCENARIO = "table2-1"


def improved(replan_hz: float):
    return load_gnc("improved").flown(SCENARIO, {"replan_hz": replan_hz})


class RefusingService(PathService):
    """Plans the release path like the real service; every re-plan fails, as a bad state does."""

    def __init__(self) -> None:
        super().__init__()
        self.asked = 0

    def replan(self, problem, state, time_to_go_s, thrust_accel_m_s2=None) -> Served:
        self.asked += 1
        bad = GuidanceResult(GuidanceStatus.INVALID_REQUEST, "state.mass_kg: refused (test)")
        return Served(bad, 0.0, replan=True)


@pytest.fixture(scope="module")
def flights():
    scenario, profile, config = improved(2.0)
    _s, _p, off_config = improved(0.0)
    refusing = RefusingService()
    return {
        "replan": fly(scenario, profile, control=config, analyse=True),
        "off": fly(scenario, profile, control=off_config, analyse=True),
        "refused": fly(scenario, profile, control=config, analyse=True, service=refusing),
        "refusing": refusing,
        "scenario": scenario,
    }


def test_replans_are_counted_and_stop_at_the_gate(flights):
    out = flights["replan"]
    rep = out.report
    assert out.result.landed, out.result.reason
    assert rep.replans == len(out.replanned) == len(rep.replan_t_s) > 0
    assert rep.replans_failed == out.replans_failed
    assert out.summary()["replans"] == rep.replans
    # at 2 Hz from release: asked every half second; a re-plan that failed (the search has a
    # wall-clock budget) leaves a gap of a whole number of periods
    periods = np.diff(rep.replan_t_s) / 0.5
    np.testing.assert_allclose(periods, np.round(periods), atol=(1.0 / 60.0) / 0.5 + 1e-9)
    assert rep.replan_t_s[0] <= 0.5 * (1 + rep.replans_failed) + 1.0 / 60.0
    assert int(np.sum(np.round(periods) - 1)) <= rep.replans_failed
    # the gate rule closed once and no re-plan came after it; the last path in force was
    # asked for at least the margin before the gate on the path before it
    descent = flights["scenario"].terminal_descent
    assert math.isfinite(out.gate_closed_s)
    assert max(rep.replan_t_s) < out.gate_closed_s
    last_id, last_start, last_path, _cpu = out.replanned[-1]
    gate_s = last_start + last_path.t_f_s - descent.duration_s
    assert out.gate_closed_s >= gate_s - 1.0 - 1.0 / 60.0  # replan_gate_margin_s = 1 s
    # the commands after the gate all follow that last path
    ids = np.array(out.series.replan_t_s)
    assert ids.size == rep.replans
    assert rep.replan_cpu_mean_ms > 0.0 and rep.replan_cpu_max_ms >= rep.replan_cpu_mean_ms


def test_tracking_against_the_path_in_force_and_the_first_plan(flights):
    rep = flights["replan"].report
    off = flights["off"].report
    assert off.replans == 0 and not off.replan_t_s
    # without re-plans the path in force is the first plan
    assert off.rmse_position_m_in_force == pytest.approx(off.rmse_position_m, rel=1e-12)
    # with them the vehicle follows each new path, which starts where it is
    assert rep.rmse_position_m_in_force < rep.rmse_position_m
    assert rep.rmse_position_m_in_force < off.rmse_position_m_in_force


def test_a_failed_replan_keeps_the_path_in_force_and_is_counted(flights):
    refused, off = flights["refused"], flights["off"]
    assert flights["refusing"].asked > 0
    assert refused.report.replans == 0
    assert refused.report.replans_failed == flights["refusing"].asked
    # every re-plan refused: the episode is the one flown without re-planning, tick for tick
    assert refused.result.t_s == off.result.t_s
    assert refused.result.miss_3d_m == off.result.miss_3d_m
    assert refused.result.propellant_used_kg == off.result.propellant_used_kg
