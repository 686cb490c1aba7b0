"""The episode judge on hand-made samples."""

import dataclasses
import math

import numpy as np
import pytest

from lander_core.scenario import EpisodeLimits
from lander_core.types import FlightPhase, GuidanceStatus, Outcome
from lander_sim.outcome import EpisodeJudge, release_refusal

pytestmark = pytest.mark.pure

LIMITS = EpisodeLimits(
    timeout_s=60.0,
    settle_window_s=5.0,
    settle_speed_m_s=0.01,
    max_tilt_deg=15.0,
    bounds_min_m=np.array([-400.0, -400.0, -20.0]),
    bounds_max_m=np.array([400.0, 400.0, 400.0]),
)
TARGET = np.array([-40.0, -10.0, -1.18])
DT = 1 / 240
NONE = (False,) * 4
ALL = (True,) * 4


def judge():
    return EpisodeJudge(LIMITS, TARGET, 1000.0, settle_hold_s=0.25)


def feed(j, t, pos=TARGET, vel=(0.0, 0.0, 0.0), tilt=0.0, feet=NONE, body=False, prop=500.0):
    j.update(t, np.asarray(pos, dtype=float), np.asarray(vel, dtype=float), tilt, feet, body, prop)
    return j.result


def test_landing_after_the_hold_with_touchdown_speed_and_miss():
    j = judge()
    feed(j, 0.0, vel=(0, 0, -0.8))
    r = feed(j, DT, vel=(0, 0, -0.3), feet=(True, False, False, False))
    assert r.phase is FlightPhase.TOUCHDOWN
    assert r.touchdown_speed_m_s == pytest.approx(0.8)  # the speed before the contact impulse
    settled = TARGET + [0.3, 0.4, 0.02]
    t = 2 * DT
    while t < 2 * DT + 0.25 - 1e-9:
        assert feed(j, t, pos=settled, vel=(0, 0, 0.005), feet=ALL).outcome is Outcome.NONE
        t += DT
    r = feed(j, t, pos=settled, feet=ALL)
    assert r.outcome is Outcome.LANDED and r.ended
    assert r.miss_horizontal_m == pytest.approx(0.5)
    assert r.miss_3d_m == pytest.approx(math.sqrt(0.25 + 0.02**2))
    assert r.propellant_used_kg == pytest.approx(500.0)
    # frozen after the end
    assert feed(j, t + DT, body=True).outcome is Outcome.LANDED


def test_a_bounce_turning_point_is_not_a_landing():
    j = judge()
    feed(j, 0.0, feet=ALL)
    feed(j, DT, feet=ALL, vel=(0, 0, 0.001))  # at rest for an instant
    r = feed(j, 2 * DT, feet=ALL, vel=(0, 0, 0.2))
    assert r.outcome is Outcome.NONE and r.phase is FlightPhase.TOUCHDOWN


def test_three_feet_is_not_landed_and_times_out_as_not_settled():
    j = judge()
    three = (True, True, True, False)
    t = 0.0
    while not j.ended:
        feed(j, t, feet=three)
        t += 0.05
    assert j.result.outcome is Outcome.NOT_SETTLED
    assert j.result.t_s == pytest.approx(5.05, abs=0.051)


@pytest.mark.parametrize(("kwargs", "outcome"), [
    ({"body": True}, Outcome.BODY_CONTACT),
    ({"pos": (0.0, 0.0, -25.0)}, Outcome.OUT_OF_BOUNDS),
    ({"prop": 0.0}, Outcome.OUT_OF_PROPELLANT),
])  # fmt: skip
def test_failures_in_flight(kwargs, outcome):
    r = feed(judge(), 1.0, **kwargs)
    assert r.outcome is outcome and r.ended and r.reason


def test_tilt_fails_only_after_touchdown():
    j = judge()
    assert feed(j, 1.0, tilt=40.0).outcome is Outcome.NONE
    r = feed(j, 1.1, tilt=16.0, feet=(True, True, False, False))
    assert r.outcome is Outcome.TILT and r.max_tilt_deg == pytest.approx(16.0)


def test_out_of_propellant_after_touchdown_is_not_a_failure():
    j = judge()
    feed(j, 1.0, feet=ALL, vel=(0, 0, 0.1))
    assert feed(j, 1.1, feet=ALL, prop=0.0, vel=(0, 0, 0.1)).outcome is Outcome.NONE


def test_timeout_in_flight():
    j = judge()
    assert feed(j, 59.9).outcome is Outcome.NONE
    assert feed(j, 60.0).outcome is Outcome.TIMEOUT


def test_touchdown_speed_is_split_into_vertical_and_horizontal_with_the_tilt():
    j = judge()
    r = feed(j, 0.0, vel=(0.3, -0.4, -1.2), tilt=8.0)
    assert math.isnan(r.touchdown_vertical_speed_m_s) and math.isnan(r.touchdown_tilt_deg)
    feed(j, DT, vel=(0.3, -0.4, -1.2), tilt=12.0)  # the largest tilt of the flight
    r = feed(j, 2 * DT, vel=(0.0, 0.0, -0.1), tilt=2.5, feet=(False, True, False, False))
    assert r.phase is FlightPhase.TOUCHDOWN
    # just before the contact: (0.3, -0.4, -1.2) m/s
    assert r.touchdown_speed_m_s == pytest.approx(1.3)
    assert r.touchdown_vertical_speed_m_s == pytest.approx(1.2)  # downward, positive
    assert r.touchdown_horizontal_speed_m_s == pytest.approx(0.5)
    assert r.touchdown_tilt_deg == 2.5  # at the first contact
    assert r.max_tilt_in_flight_deg == 12.0
    # after touchdown the flight's largest tilt stays; the judge's max_tilt_deg runs on
    r = feed(j, 3 * DT, tilt=14.0, feet=ALL)
    assert r.max_tilt_in_flight_deg == 12.0 and r.max_tilt_deg == 14.0


def test_a_hard_landing_fails_at_the_first_contact_only_with_a_limit():
    from dataclasses import replace

    limited = EpisodeJudge(
        replace(LIMITS, max_touchdown_speed_m_s=0.5), TARGET, 1000.0, settle_hold_s=0.25
    )
    feed(limited, 0.0, vel=(0.0, 0.0, -0.6))
    r = feed(limited, DT, vel=(0.0, 0.0, -0.1), feet=ALL)
    assert r.outcome is Outcome.HARD_LANDING and r.ended
    assert r.reason == "touchdown at 0.60 m/s, over the limit 0.5 m/s"
    assert r.touchdown_speed_m_s == pytest.approx(0.6)
    # under the limit: the episode goes on to the settle window; without a limit it always does
    for limits, speed in ((replace(LIMITS, max_touchdown_speed_m_s=0.5), 0.45), (LIMITS, 3.0)):
        j = EpisodeJudge(limits, TARGET, 1000.0, settle_hold_s=0.25)
        feed(j, 0.0, vel=(0.0, 0.0, -speed))
        r = feed(j, DT, vel=(0.0, 0.0, -0.1), feet=ALL)
        assert r.phase is FlightPhase.TOUCHDOWN and r.outcome is Outcome.NONE


# --- from outside: aborts, and whether a plan is flown at all ----------------------------------


def test_an_abort_in_flight_ends_aborted_with_its_reason_even_after_a_result_was_read():
    j = judge()
    r = feed(j, 0.0, pos=TARGET + [0.0, 0.0, 30.0])
    assert r.outcome is Outcome.NONE  # the result of the running episode is read (and cached)
    r = j.abort(1.5, "reset into episode 2 before this one ended")
    assert r.ended and r.outcome is Outcome.ABORTED and r.t_s == 1.5
    assert r.reason == "reset into episode 2 before this one ended"
    assert j.result == r


@pytest.mark.parametrize("outcome", [Outcome.NOT_FLOWN, Outcome.COMMANDS_LOST])
def test_an_abort_may_name_the_other_outside_outcomes(outcome):
    j = judge()
    feed(j, 0.0, pos=TARGET + [0.0, 0.0, 30.0])
    r = j.abort(2.0, "why")
    assert r.outcome is Outcome.ABORTED  # the default
    j2 = judge()
    feed(j2, 0.0, pos=TARGET + [0.0, 0.0, 30.0])
    assert j2.abort(2.0, "why", outcome).outcome is outcome


def test_an_abort_keeps_the_verdict_of_an_ended_episode_and_refuses_the_judges_outcomes():
    j = judge()
    feed(j, 0.0, body=True)
    assert j.result.outcome is Outcome.BODY_CONTACT
    assert j.abort(3.0, "late").outcome is Outcome.BODY_CONTACT
    assert j.result.reason == "the body touched the ground"
    with pytest.raises(ValueError, match="LANDED"):
        judge().abort(0.0, "no", Outcome.LANDED)


@pytest.mark.parametrize(
    "status, message, fly_min, flown, words",
    [
        (GuidanceStatus.OPTIMAL, "", False, True, ""),
        (GuidanceStatus.MIN_LANDING_ERROR, "2300 m short", True, True, ""),
        (
            GuidanceStatus.MIN_LANDING_ERROR,
            "2300 m short",
            False,
            False,
            "guidance min_landing_error: 2300 m short; the scenario does not fly",
        ),
        (GuidanceStatus.INFEASIBLE, "not enough thrust", True, False, "guidance infeasible: not"),
        (
            GuidanceStatus.INVALID_REQUEST,
            "z = -5 below",
            False,
            False,
            "guidance invalid_request: z",
        ),
        (GuidanceStatus.ERROR, "error", False, False, "guidance error"),
    ],
)
def test_the_release_rule(status, message, fly_min, flown, words):
    limits = dataclasses.replace(LIMITS, fly_min_landing_error=fly_min)
    refusal = release_refusal(status, message, limits)
    assert (refusal == "") is flown
    assert refusal.startswith(words)
    if status is GuidanceStatus.ERROR:
        assert refusal == "guidance error"  # a message that only repeats the status is not shown
