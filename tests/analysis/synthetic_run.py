"""A synthetic two-episode recording whose metrics are known by construction.

Messages are encoded with ``mcap-ros2-support`` from the installed schemas and written by the
project's own writer, so nothing here needs rclpy.

Episode 1 (path A, landed): states at 60 Hz from t = 0 to the first foot contact at t = 6 s.
- position = planned position + (0.3, 0.4, 0): RMSE 0.5 m (time-indexed);
- velocity = planned velocity + (0, 0, 0.2): RMSE 0.2 m/s;
- mass = 2000 - 12 t while the plan is 2000 - 10 t: mass error -2 t, mass-rate error -2 kg/s;
- attitude: a constant 2 degree roll;
- controller ticks ctrlCnt = simCnt - (sim ticks repeated so far), with a repeated sim tick
  every 30 ticks, so T is 1 before the first repeat, 2 on repeats and 0 otherwise;
- WAITING states before release and states after touchdown carry absurd values that must not
  enter any metric.
Episode 2 (path B, tilted): same timing, attitude angle 1 + sin(t) degrees about x, |Q| of
command c = 50 + c mod 7.

Timing, both episodes: the command published at sim tick k was computed from state k - 1 and is
applied at tick k (age 1); on a repeated tick the previous command is applied again (age 2). The
controller's timing report after each command says it skipped one tick after each repeat (a
deadline miss), in mode realtime. Episode 2's messages are logged 2 % slower than simulated
time runs (the simulator falls behind the wall clock by 2 % of the flight).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from mcap_ros2._dynamic import serialize_dynamic

from lander_analysis.mcap_record import McapRecordWriter, QosProfile, WriterConfig, schema_text
from lander_msgs_py import topics

RATE_HZ = 60.0
T_F_S = 6.0
N_FLIGHT = int(T_F_S * RATE_HZ)  # index of the touchdown state
N_AFTER = 30  # states after touchdown
REPEAT_EVERY = 30
POS_OFFSET = np.array([0.3, 0.4, 0.0])
VEL_OFFSET = np.array([0.0, 0.0, 0.2])
ROLL_DEG = 2.0

TYPES = {t.name: t.type_name for t in topics.LANDER_TOPICS}


@dataclass(frozen=True)
class PlannedPath:
    r0: np.ndarray
    v: np.ndarray  # constant velocity
    m0: float = 2000.0
    m_dot: float = -10.0
    t_f: float = T_F_S
    n: int = 61

    @property
    def t(self) -> np.ndarray:
        return np.linspace(0.0, self.t_f, self.n)

    def pos(self, t) -> np.ndarray:
        return self.r0 + np.outer(np.atleast_1d(t), self.v)

    def mass(self, t) -> np.ndarray:
        return self.m0 + self.m_dot * np.atleast_1d(t)


PATH_A = PlannedPath(r0=np.array([12.0, -6.0, 30.0]), v=np.array([-2.0, 1.0, -5.0]))
PATH_B = PlannedPath(r0=np.array([0.0, 6.0, 36.0]), v=np.array([0.0, -1.0, -6.0]))


def repeated(k: int) -> bool:
    return k > 0 and k % REPEAT_EVERY == 0


def ctrl_tick(k: int) -> int:
    """ctrlCnt of the command applied at sim tick k (0: none yet)."""
    return 0 if k == 0 else k - sum(1 for j in range(1, k + 1) if repeated(j))


def expected_sched(ticks: np.ndarray) -> np.ndarray:
    """T at each sim tick >= 2 (ticks 0 and 1 have no previous ratio)."""
    out = []
    for k in ticks:
        if k < 2:
            out.append(math.nan)
        elif repeated(int(k)):
            out.append(2.0)
        elif ctrl_tick(int(k)) == k:
            out.append(1.0)
        else:
            out.append(0.0)
    return np.array(out)


def residual_q(c: int) -> float:
    return 50.0 + (c % 7)


def roll_deg(episode: int, t: float) -> float:
    return ROLL_DEG if episode == 1 else 1.0 + math.sin(t)


def _stamp(t_s: float) -> dict:
    ns = int(round(max(t_s, 0.0) * 1e9))
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def _header(t_s: float, frame: str = "world") -> dict:
    return {"stamp": _stamp(t_s), "frame_id": frame}


def _vec(v) -> dict:
    return {"x": float(v[0]), "y": float(v[1]), "z": float(v[2])}


def path_message(p: PlannedPath) -> dict:
    t = p.t
    pos = p.pos(t)
    return {
        "header": _header(0.0),
        "status": 0,
        "message": "synthetic",
        "t_f_s": p.t_f,
        "fuel_kg": float(-p.m_dot * p.t_f),
        "gravity": _vec([0.0, 0.0, -9.81]),
        "t_s": t.tolist(),
        "position_m": pos.ravel().tolist(),
        "velocity_m_s": np.tile(p.v, (p.n, 1)).ravel().tolist(),
        "accel_thrust_m_s2": np.tile([0.0, 0.0, 9.81], (p.n, 1)).ravel().tolist(),
        "mass_kg": p.mass(t).tolist(),
        "sigma_m_s2": np.full(p.n, 9.81).tolist(),
    }


def state_message(
    episode: int,
    p: PlannedPath,
    k: int,
    phase: int,
    *,
    absurd: bool = False,
    t_s: float | None = None,
) -> dict:
    t = k / RATE_HZ if t_s is None else t_s
    pos = p.pos(t)[0] + POS_OFFSET
    vel = p.v + VEL_OFFSET
    mass = 2000.0 - 12.0 * t
    half = math.radians(roll_deg(episode, t)) / 2.0
    quat = {"x": math.sin(half), "y": 0.0, "z": 0.0, "w": math.cos(half)}
    if absurd:
        pos, vel, mass = pos + 1000.0, vel + 1000.0, mass - 1000.0
        quat = {"x": 0.0, "y": 1.0, "z": 0.0, "w": 0.0}
    contact = [k >= N_FLIGHT] * 4
    return {
        "header": _header(t),
        "episode": episode,
        "tick": k,
        "t_s": t,
        "position": _vec(pos),
        "velocity": _vec(vel),
        "orientation": quat,
        "angular_velocity": _vec([0, 0, 0]),
        "mass_kg": mass,
        "propellant_kg": mass - 728.28,
        "com_body": _vec([0, 0, 0]),
        "foot_contact": contact,
        "phase": phase,
    }


def command_message(episode: int, c: int, state_tick: int) -> dict:
    return {
        "header": _header(state_tick / RATE_HZ, "body"),
        "episode": episode,
        "tick": c,
        "state_tick": state_tick,
        "upper_n": [0.0, 10.0, 20.0, 30.0],
        "lower_n": [4000.0 + c, 4100.0, 4200.0, 4300.0],
        "residual_q_n": residual_q(c),
        "t_ref_s": state_tick / RATE_HZ,
        "thrust_off": False,
    }


def applied_message(episode: int, k: int) -> dict:
    c = ctrl_tick(k)
    return {
        "header": _header(k / RATE_HZ, "body"),
        "episode": episode,
        "tick": k,
        "command_tick": c,
        "stale": False,
        "upper_n": [0.0, 10.0, 20.0, 30.0],
        "lower_n": [4000.0 + c, 4100.0, 4200.0, 4300.0],
        "mass_flow_kg_s": 12.0,
    }


def timing_message(episode: int, c: int, state_tick: int, skipped: int) -> dict:
    t = state_tick / RATE_HZ
    return {
        "header": _header(t, ""),
        "event": 0,  # EVENT_TIMER
        "mode": "realtime",
        "episode": episode,
        "state_tick": state_tick,
        "command_tick": c,
        "period_s": 1.0 / RATE_HZ,
        "due": _stamp(t),
        "lateness_s": 0.001,
        "skipped": skipped,
        "handled_until": _stamp(t),
        "next_due": _stamp(t + 1.0 / RATE_HZ),
        "requests_sent": 1,
        "requests_answered": 1,
    }


#: Wall time per simulated time in the log times of each episode.
LOG_STRETCH = {1: 1.0, 2: 1.02}


def status_message(
    episode: int, phase: int, outcome: int, reason: str, t: float, fuel: float
) -> dict:
    return {
        "header": _header(t),
        "episode": episode,
        "phase": phase,
        "outcome": outcome,
        "reason": reason,
        "t_s": t,
        "tick": int(t * RATE_HZ),
        "touchdown_speed_m_s": 0.8 if outcome else math.nan,
        "miss_distance_m": 0.12 if outcome else math.nan,
        "miss_horizontal_m": 0.1 if outcome else math.nan,
        "fuel_used_kg": fuel,
        "stale_commands": 0,
        "rejected_commands": 0,
    }


EPISODES = {1: (PATH_A, 1, "all four feet down and at rest"), 2: (PATH_B, 3, "tilt 20 deg")}


def encoder(topic: str):
    """The CDR encoder of a topic's message type (a dict of fields in, bytes out)."""
    return serialize_dynamic(TYPES[topic], schema_text(TYPES[topic]))[TYPES[topic]]


def write_synthetic_run(
    path: Path,
    *,
    chunk_size_bytes: int = 16 * 1024,
    extra: tuple[tuple[str, bytes, float], ...] = (),
    timing: bool = True,
    first_episode: int = 1,
) -> Path:
    """Writes the two episodes into ``path`` and returns it; ``extra`` adds raw messages
    ``(topic, payload, log time s)`` as a recorder would store whatever was published; without
    ``timing`` it has no controller timing reports, like a recording made before they existed;
    ``first_episode`` numbers them from there (a graph that flew episodes before the recording)."""
    encoders = {t: encoder(t) for t in TYPES}
    with McapRecordWriter(path, WriterConfig(chunk_size_bytes=chunk_size_bytes)) as w:
        for t in topics.LANDER_TOPICS:  # offered as the real graph offers them
            if t is topics.TIMING and not timing:
                continue
            qos = QosProfile(
                durability="transient_local" if t.latched else "volatile", depth=t.depth
            )
            w.add_channel(t.name, t.type_name, [qos])

        def put(topic: str, msg: dict, log_s: float) -> None:
            w.write(topic, encoders[topic](msg), int(round(log_s * 1e9)))

        for key, (p, outcome, reason) in EPISODES.items():
            base, episode = 100.0 * key, key - 1 + first_episode
            put(topics.PATH.name, path_message(p), base - 2.0)
            for i in range(5):  # held before release
                put(
                    topics.STATE.name,
                    state_message(episode, p, 0, 1, absurd=True, t_s=0.0),
                    base - 1.0 + 0.1 * i,
                )
            for k in range(N_FLIGHT + N_AFTER + 1):
                t_log = base + LOG_STRETCH[key] * k / RATE_HZ
                phase = 2 if k < N_FLIGHT else (3 if k < N_FLIGHT + N_AFTER else 4)
                if k == 0:
                    put(topics.STATUS.name, status_message(episode, 2, 0, "", 0.0, 0.0), t_log)
                if not repeated(k) and k > 0:
                    put(topics.COMMAND.name, command_message(episode, ctrl_tick(k), k - 1), t_log)
                    if timing:
                        msg = timing_message(episode, ctrl_tick(k), k - 1, int(repeated(k - 1)))
                        put(topics.TIMING.name, msg, t_log + 5e-5)
                put(topics.APPLIED.name, applied_message(episode, k), t_log + 1e-4)
                put(
                    topics.STATE.name,
                    state_message(episode, p, k, phase, absurd=k > N_FLIGHT),
                    t_log + 2e-4,
                )
            put(
                topics.STATUS.name,
                status_message(episode, 4, outcome, reason, T_F_S + 0.5, 72.0 + key),
                base + LOG_STRETCH[key] * (N_FLIGHT + N_AFTER) / RATE_HZ + 0.01,
            )
        for topic, payload, log_s in extra:
            w.write(topic, payload, int(round(log_s * 1e9)))
    return path
