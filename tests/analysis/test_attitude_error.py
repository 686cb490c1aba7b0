"""The attitude error is measured against the attitude reference each command was computed for:
the rule that finds it at a state, the field's trip through the message, and an offline episode
of each GNC against an independent calculation from its states."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from lander_analysis.episode import attitude_reference_at
from lander_analysis.recording import CommandSeries
from lander_bringup import offline
from lander_control.gnc import load_gnc
from lander_core import rotations
from lander_core.profile import load_profile
from lander_core.scenario import load_scenario
from lander_core.types import FlightPhase, ThrustCommand

UPRIGHT = np.array([0.0, 0.0, 0.0, 1.0])


def tilted(deg: float) -> np.ndarray:
    half = math.radians(deg) / 2.0
    return np.array([math.sin(half), 0.0, 0.0, math.cos(half)])


def commands(state_ticks, q_refs) -> CommandSeries:
    n = len(state_ticks)
    zeros = np.zeros(n)
    return CommandSeries(
        tick=np.arange(1, n + 1), state_tick=np.asarray(state_ticks), upper_n=np.zeros((n, 4)),
        lower_n=np.zeros((n, 4)), residual_q_n=zeros, t_ref_s=zeros,
        thrust_off=np.zeros(n, dtype=bool), t_s=zeros, log_time_ns=np.zeros(n, dtype=np.int64),
        attitude_ref=None if q_refs is None else np.asarray(q_refs, dtype=float),
    )  # fmt: skip


def test_the_latest_command_computed_up_to_a_tick_gives_its_reference():
    a, b, c = tilted(5.0), tilted(10.0), tilted(15.0)
    # out of order on purpose: a command computed from tick 6 arrives before one from tick 4
    cmds = commands([2, 6, 4], [a, c, b])
    got = attitude_reference_at(cmds, np.array([0, 1, 2, 3, 4, 5, 6, 9]))
    assert_allclose(got, [UPRIGHT, UPRIGHT, a, a, b, b, c, c])


def test_commands_without_a_reference_mean_upright():
    assert_allclose(attitude_reference_at(commands([1, 2], None), np.array([1, 2, 3])),
                    np.tile(UPRIGHT, (3, 1)))  # fmt: skip
    assert attitude_reference_at(commands([], None), np.array([], dtype=int)).shape == (0, 4)


def test_the_reference_survives_the_message():
    pytest.importorskip("lander_msgs")
    from lander_msgs_py.convert import command_to_msg
    from lander_msgs_py.decode import attitude_reference, msg_to_command

    q = tilted(12.0)
    cmd = ThrustCommand(upper_n=np.zeros(4), lower_n=np.ones(4), attitude_ref=q)
    assert_allclose(msg_to_command(command_to_msg(cmd)).attitude_ref, q)
    # a recording made before commands carried one, or zeros: upright
    assert_allclose(attitude_reference(None), UPRIGHT)
    assert_allclose(attitude_reference([0.0, 0.0, 0.0, 0.0]), UPRIGHT)


def _flight_angles_deg(episode, q_ref_of) -> np.ndarray:
    """Independent of the analysis: the rotation angle between each flown state, release to
    touchdown, and the reference of the command computed from it (or from the latest before)."""
    t_f = episode.report.t_f_measured_s
    angles = []
    q_ref = UPRIGHT
    by_state = {cmd.state_tick: cmd for cmd in episode.commands}
    for state in episode.states:
        if state.tick in by_state:
            q_ref = q_ref_of(by_state[state.tick])
        if state.t_s < 0.0 or state.t_s > t_f or state.phase < FlightPhase.FLYING:
            continue
        d = rotations.multiply(rotations.inverse(q_ref), state.q_world_body)
        angles.append(math.degrees(2.0 * math.atan2(np.linalg.norm(d[:3]), abs(d[3]))))
    return np.array(angles)


@pytest.mark.sim
@pytest.mark.parametrize("gnc_name", ["paper", "improved"])
def test_attitude_rmse_is_against_the_reference_each_command_followed(gnc_name):
    gnc = load_gnc(gnc_name)
    profile = load_profile("gfoldlander")
    config = gnc.controller_config(profile.name)
    episode = offline.fly(
        gnc.apply(load_scenario("table2-1"), config), profile, control=config,
        keep_states=True, analyse=True,
    )  # fmt: skip
    assert episode.result.landed
    against_ref = _flight_angles_deg(episode, lambda cmd: cmd.attitude_ref)
    against_upright = _flight_angles_deg(episode, lambda cmd: UPRIGHT)
    rmse = episode.report.rmse_attitude_deg
    assert rmse == pytest.approx(math.sqrt(np.mean(against_ref**2)), rel=0.02)
    if gnc_name == "paper":  # its reference is upright
        assert_allclose(against_ref, against_upright)
    else:  # the body follows the thrust: its error is well below the tilt the plan asks for
        assert rmse < 0.5 * math.sqrt(np.mean(against_upright**2))
