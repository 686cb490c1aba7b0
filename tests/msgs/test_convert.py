"""Messages and dataclasses convert both ways without loss (no running graph needed)."""

from __future__ import annotations

import numpy as np
import pytest

from lander_core import types

convert = pytest.importorskip("lander_msgs_py.convert", reason="lander_msgs not built")

pytestmark = pytest.mark.pure


def _state() -> types.VehicleState:
    return types.VehicleState(
        t_s=1.25,
        tick=75,
        pos_world_m=np.array([1.0, 2.0, 3.0]),
        vel_world_m_s=np.array([-0.5, 0.25, -4.0]),
        q_world_body=np.array([0.0, 0.0, np.sin(0.1), np.cos(0.1)]),
        omega_world_rad_s=np.array([0.01, -0.02, 0.03]),
        mass_kg=2100.5,
        com_body_m=np.array([0.0, 0.0, -0.12]),
        foot_contacts=(True, False, True, False),
        phase=types.FlightPhase.TOUCHDOWN,
    )


def test_state_round_trip():
    state = _state()
    msg = convert.state_to_msg(state, episode=3, propellant_kg=1372.2)
    assert msg.header.frame_id == "world" and msg.episode == 3
    assert msg.header.stamp.sec == 1 and msg.header.stamp.nanosec == 250_000_000
    back = convert.msg_to_state(msg)
    for name in ("pos_world_m", "vel_world_m_s", "q_world_body", "omega_world_rad_s", "com_body_m"):
        np.testing.assert_array_equal(getattr(back, name), getattr(state, name))
    assert (back.t_s, back.tick, back.mass_kg) == (state.t_s, state.tick, state.mass_kg)
    assert back.foot_contacts == state.foot_contacts and back.phase is state.phase


def test_command_round_trip():
    cmd = types.ThrustCommand(
        upper_n=np.array([0.0, 100.0, 200.0, 300.0]),
        lower_n=np.array([6000.0, 6100, 6200, 6300]),
        tick=12,
        state_tick=11,
        residual_q_n=0.5,
        t_ref_s=0.2,
        t_s=0.2,
    )
    msg = convert.command_to_msg(cmd, episode=2)
    back = convert.msg_to_command(msg)
    np.testing.assert_array_equal(back.all_n, cmd.all_n)
    assert (back.tick, back.state_tick, back.residual_q_n, back.t_ref_s) == (12, 11, 0.5, 0.2)
    assert msg.episode == 2 and not msg.thrust_off


def test_path_round_trip_keeps_row_order():
    n = 7
    t = np.linspace(0.0, 3.0, n)
    pos = np.column_stack([t, 2 * t, 3 * t])
    path = types.GuidancePath(
        t_s=t,
        pos_world_m=pos,
        vel_world_m_s=pos + 1,
        accel_thrust_m_s2=pos + 2,
        mass_kg=2000 - t,
        sigma_m_s2=np.full(n, 9.0),
        status=types.GuidanceStatus.MIN_LANDING_ERROR,
        fuel_kg=3.0,
        message="closest point",
        gravity_m_s2=np.array([0.0, 0.0, -3.71]),
    )
    msg = convert.path_to_msg(path)
    assert list(msg.position_m[:6]) == [0.0, 0.0, 0.0, 0.5, 1.0, 1.5]
    back = convert.msg_to_path(msg)
    np.testing.assert_array_equal(back.pos_world_m, pos)
    np.testing.assert_array_equal(back.accel_thrust_m_s2, pos + 2)
    assert back.status is types.GuidanceStatus.MIN_LANDING_ERROR and back.t_f_s == 3.0
    np.testing.assert_array_equal(back.gravity_m_s2, [0.0, 0.0, -3.71])


def test_inconsistent_path_message_is_refused():
    msg = convert.path_to_msg(
        types.GuidancePath(
            t_s=np.array([0.0, 1.0]),
            pos_world_m=np.zeros((2, 3)),
            vel_world_m_s=np.zeros((2, 3)),
            accel_thrust_m_s2=np.zeros((2, 3)),
            mass_kg=np.ones(2),
            sigma_m_s2=np.ones(2),
        )
    )
    msg.mass_kg = [1.0]
    with pytest.raises(ValueError, match="mass_kg has 1 nodes, t_s has 2"):
        convert.msg_to_path(msg)


def test_enum_values_match_message_constants():
    from lander_msgs.msg import EpisodeStatus, GuidancePath, LanderState

    for phase in types.FlightPhase:
        assert getattr(LanderState, f"PHASE_{phase.name}") == phase.value
    for outcome in types.Outcome:
        assert getattr(EpisodeStatus, f"OUTCOME_{outcome.name}") == outcome.value
    for status in types.GuidanceStatus:
        assert getattr(GuidancePath, f"STATUS_{status.name}") == status.value


def test_status_carries_the_judges_touchdown_figures():
    from lander_sim.outcome import EpisodeResult

    result = EpisodeResult(
        phase=types.FlightPhase.ENDED, outcome=types.Outcome.HARD_LANDING, reason="hard",
        t_s=12.5, touchdown_t_s=12.0, touchdown_speed_m_s=1.3,
        touchdown_vertical_speed_m_s=1.2, touchdown_horizontal_speed_m_s=0.5,
        touchdown_tilt_deg=2.5, miss_horizontal_m=0.1, miss_3d_m=0.2, propellant_used_kg=400.0,
        max_tilt_deg=3.0, max_tilt_in_flight_deg=14.0,
    )  # fmt: skip
    msg = convert.status_to_msg(
        episode=3, phase=result.phase, outcome=result.outcome, reason=result.reason,
        t_s=result.t_s, tick=750, touchdown_speed_m_s=result.touchdown_speed_m_s,
        miss_distance_m=result.miss_3d_m, miss_horizontal_m=result.miss_horizontal_m,
        fuel_used_kg=result.propellant_used_kg, stale_commands=0, rejected_commands=0,
        **convert.result_status_fields(result),
    )  # fmt: skip
    assert msg.outcome == msg.OUTCOME_HARD_LANDING
    assert (msg.touchdown_vertical_speed_m_s, msg.touchdown_horizontal_speed_m_s) == (1.2, 0.5)
    assert (msg.touchdown_tilt_deg, msg.max_tilt_in_flight_deg) == (2.5, 14.0)
    # left out (an older caller): NaN, never a number that looks measured
    bare = convert.status_to_msg(
        episode=3, phase=result.phase, outcome=result.outcome, reason="", t_s=0.0, tick=0,
        touchdown_speed_m_s=1.3, miss_distance_m=0.2, miss_horizontal_m=0.1, fuel_used_kg=0.0,
        stale_commands=0, rejected_commands=0,
    )  # fmt: skip
    assert np.isnan(bare.touchdown_vertical_speed_m_s) and np.isnan(bare.touchdown_tilt_deg)


def test_yaml_echo_layout_matches_ros2_topic_echo():
    from lander_msgs_py.yaml_echo import message_to_yaml

    cmd = types.ThrustCommand(upper_n=np.zeros(4), lower_n=np.array([1.5, 2, 3, 4]), tick=5)
    text = message_to_yaml(convert.command_to_msg(cmd))
    assert text.startswith("header:\n  stamp:\n    sec: 0\n    nanosec: 0\n  frame_id: body\n")
    assert "tick: 5\n" in text and "lower_n:\n- 1.5\n- 2.0\n- 3.0\n- 4.0\n" in text
    assert "thrust_off: false\n" in text


def test_the_episode_status_carries_every_command_count():
    msg = convert.status_to_msg(
        episode=2, phase=types.FlightPhase.ENDED, outcome=types.Outcome.LANDED, reason="ok",
        t_s=1.0, tick=60, touchdown_speed_m_s=0.5, miss_distance_m=0.1, miss_horizontal_m=0.1,
        fuel_used_kg=3.0, stale_commands=4, rejected_commands=5, oversize_commands=6,
    )  # fmt: skip
    assert (msg.stale_commands, msg.rejected_commands, msg.oversize_commands) == (4, 5, 6)
    from lander_analysis.recording import StatusRecord

    assert StatusRecord.from_message(msg).oversize_commands == 6
