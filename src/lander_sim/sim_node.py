"""``sim_node``: the pybullet plant on the graph.

Publishes ``/lander/state`` (``LanderState``, 60 Hz by default), ``/lander/thrust_applied`` (what
the plant applied after clipping), ``/lander/episode_status`` on every change (latched) and, in
``fast`` mode, ``/clock``; subscribes ``/lander/thrust_cmd``; serves ``/lander/sim/reset``.

Modes (parameter ``mode``):
- ``realtime``: a wall-clock timer steps and publishes at ``publish_hz``; the latest command is
  applied, so the controller's own executor and DDS timing give the paper's scheduling disturbance;
- ``fast``: the same in simulation time on ``/clock``, at up to ``time_factor`` times real time;
  the clock moves only once the controller's timing reports (``/lander/control/timing``) say it
  has done its work for the current instant (:mod:`lander_sim.fast_clock`), so the run gets the
  scheduling of realtime on an ideal machine, only faster; ``fast_barrier: false`` lets the clock
  run free instead;
- ``lockstep``: a state is published and the plant steps only when the command computed from that
  very state has arrived: no scheduling disturbance, repeatable bit for bit.

In lockstep and fast mode ``latency_model`` injects a command age (:mod:`lander_core.latency`):
each step flies the command computed from a state that many ticks back, drawn reproducibly.
``faults`` injects faults on purpose (:mod:`lander_core.faults`): dropped commands (counted),
delayed commands (in lockstep and fast mode a command age added to the model's) and a frozen
state stream (counted).

A command with NaN, infinite or negative thrusts never reaches the physics: it is refused and
counted. A command above the profile's limit per thruster (``thrusters.clip.max_n``) is clipped
by the plant like every command, and counted and logged as oversize. A reset puts the vehicle at
the scenario's r_0 and holds it there (``PHASE_WAITING``) until the first command of the new
episode arrives; a reset the node cannot carry out (a scenario file that is missing, malformed,
too large, not text, or a token that is not the run's) answers ``success = false`` with the
reason and changes nothing. A reset into a new episode while one runs ends that one ABORTED; a
reset request with an ``abort_reason`` ends the current episode with that reason and starts none
(the bringup's way to end an episode whose controller stopped, or an interrupted run). At an
episode's end the node waits (at most :data:`FINAL_ACK_S` per topic) until every subscriber has
acknowledged the last state and applied thrust, publishes the final status and waits for that
too, so a bringup that stops the simulator once it has the status loses nothing of the record.

Release: the first command carries the status of the guidance's plan. A plan the scenario does
not fly (:func:`lander_sim.outcome.release_refusal`: a failed plan, or a min-landing-error plan
unless ``episode.fly_min_landing_error``) ends the episode NOT_FLOWN with the guidance's reason,
and the vehicle is never released. In flight (realtime and fast), no command for
``command_loss_s`` of simulation time ends it COMMANDS_LOST.
Parameters: ``config/nodes/common.yaml`` (scenario, profile, mode), ``config/nodes/sim.yaml`` and
``config/nodes/run.yaml`` (the run token, see :mod:`lander_msgs_py.rosenv`).
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from builtin_interfaces.msg import Time
from lander_msgs.msg import ControlTiming, EpisodeStatus, ThrustCommand
from lander_msgs.srv import ResetEpisode
from rclpy.duration import Duration
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from lander_core.faults import CommandDrop, CommandHold, StateFreeze, delay_ticks
from lander_core.latency import DelayLine
from lander_core.scenario import load_scenario
from lander_core.types import FlightPhase, GuidanceStatus, Outcome, RunMode, VehicleState
from lander_core.validate import ConfigError, shown
from lander_msgs_py import rosenv, topics
from lander_msgs_py.convert import (
    applied_to_msg,
    result_status_fields,
    state_to_msg,
    status_to_msg,
    time_msg,
)
from lander_msgs_py.node_main import run_node
from lander_msgs_py.params import COMMON_FILE, declare_from_file, run_choice
from lander_sim.config import PARAMETER_FILE, SimNodeConfig
from lander_sim.fast_clock import Action, ControllerReport, FastClock, SimSide
from lander_sim.outcome import release_refusal
from lander_sim.plant import command_expired, plant_for_scenario

#: Warnings about refused or stale commands are logged at most this often (s, wall).
WARN_PERIOD_S = 2.0
#: Fast mode: the shortest period of the wall timer that paces the clock, s. It runs only while
#: the clock waits for its rate (outside an episode, or faster than ``time_factor``); a clock
#: waiting for the controller is moved by the controller's messages.
MIN_POLL_S = 0.001
#: Fast mode: how often a clock waiting for the controller looks at its deadline, s (wall).
DEADLINE_POLL_S = 0.05
#: Fast mode: the most clock moves one callback makes (callbacks stay short).
MOVES_PER_CALLBACK = 4
#: Phases in which an episode is running (the fast clock keeps in step with the controller).
RUNNING = (FlightPhase.WAITING, FlightPhase.FLYING, FlightPhase.TOUCHDOWN)
#: Phases in which the vehicle is released.
IN_FLIGHT = (FlightPhase.FLYING, FlightPhase.TOUCHDOWN)
#: At an episode's end, how long the simulator waits for every matched subscriber to acknowledge
#: the last message of each of its streams and then the final status (s, wall, per topic): a
#: bringup stops the simulator as soon as it has the status, and the recorder must have the
#: episode's last state by then. A subscriber that stopped without leaving the graph (a killed
#: node) uses all of it, once per topic.
FINAL_ACK_S = 0.5


def guidance_of(msg: ThrustCommand) -> tuple[GuidanceStatus | None, str]:
    """The guidance status a command carries (None: a value no status has) and its message."""
    try:
        status = GuidanceStatus(int(msg.guidance_status))
    except ValueError:
        status = None
    return status, str(msg.guidance_message)


def ns_of(stamp) -> int:
    """A ``builtin_interfaces/Time`` in integer nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def report_of(msg: ControlTiming) -> ControllerReport:
    return ControllerReport(
        episode=int(msg.episode),
        state_tick=int(msg.state_tick),
        command_tick=int(msg.command_tick),
        handled_until_ns=ns_of(msg.handled_until),
        next_due_ns=ns_of(msg.next_due),
        requests_sent=int(msg.requests_sent),
        requests_answered=int(msg.requests_answered),
    )


#: A thrust counts as oversize above the profile's ``max_n`` by more than this fraction of it
#: (the allocation's own bound is ``max_n``; its solver may pass it by round-off).
OVERSIZE_TOLERANCE = 1e-6


def command_problem(msg: ThrustCommand) -> str:
    """Why a command must not reach the physics ("" when it may)."""
    values = np.concatenate(
        [np.asarray(msg.upper_n, dtype=float), np.asarray(msg.lower_n, dtype=float)]
    )
    if not np.all(np.isfinite(values)):
        return f"non-finite thrust {values.tolist()}"
    if np.any(values < 0.0):
        return f"negative thrust {values.tolist()}"
    return ""


def oversize_thrust_n(msg: ThrustCommand, max_n: float) -> float:
    """The largest thrust of a command when it is above ``max_n`` (beyond the tolerance), else 0."""
    largest = max(float(np.max(msg.upper_n)), float(np.max(msg.lower_n)))
    return largest if largest > max_n * (1.0 + OVERSIZE_TOLERANCE) else 0.0


class SimNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__("sim_node", **kwargs)
        params = declare_from_file(self, COMMON_FILE, PARAMETER_FILE, rosenv.RUN_PARAMETERS)
        self._run_token = params.pop(rosenv.RUN_TOKEN_PARAMETER)
        run = run_choice(params, "sim")
        self.mode, self.scenario, self.profile = run.mode, run.scenario, run.profile
        node = SimNodeConfig.from_mapping(params)
        self.time_factor = node.time_factor
        self.frames_dir = Path(node.frames_dir) if node.frames_dir else None
        self.frames_every = node.frames_every
        self.waiting_republish_s = node.waiting_republish_s
        self.latency = node.latency
        self.latency_seed = node.latency_seed
        self.faults = node.graph_faults
        self.fault_seed = node.fault_seed
        self.command_loss_s = node.command_loss_s
        if self.latency is not None and self.mode is RunMode.REALTIME:
            raise ConfigError(
                "sim.latency_model: an injected command age needs mode lockstep or fast "
                "(realtime has the machine's own)"
            )
        self.config = node.plant
        s = self.scenario
        self.plant = plant_for_scenario(self.profile, s, config=self.config, gui=node.gui)

        self.episode = 0
        self.phase = FlightPhase.IDLE
        self.clock_s = 0.0  # simulation time across episodes (monotonic, on /clock)
        self.state = None
        self._cmd: ThrustCommand | None = None
        self._cmd_arrival_t_s = 0.0
        self._cmd_tick_seen = 0  # latest command tick of the episode (accepted or not)
        self._delay: DelayLine[ThrustCommand] | None = None
        self._drop: CommandDrop | None = None
        self._hold: CommandHold[ThrustCommand] | None = None
        self._freeze = StateFreeze(self.faults.freeze) if self.faults.freeze else None
        self._shown: tuple[VehicleState, float] | None = None  # last state published unfrozen
        self._last_command_t_s = 0.0  # simulation time of the latest command received
        self._guidance: tuple[int, str] = (EpisodeStatus.GUIDANCE_UNKNOWN, "")
        self._fast = (
            FastClock(
                self.config.publish_hz,
                self.time_factor,
                deadline_s=node.barrier_deadline_s,
                service_deadline_s=node.service_deadline_s,
                barrier=node.fast_barrier,
            )
            if self.mode is RunMode.FAST
            else None
        )
        self._misses_warned = 0
        self._stale = 0
        self._rejected = 0
        self._oversize = 0
        self._dropped = 0
        self._frozen = 0
        self._last_warn = {}
        self._last_status_key = None

        self._state_pub = topics.publisher(self, topics.STATE)
        self._applied_pub = topics.publisher(self, topics.APPLIED)
        self._status_pub = topics.publisher(self, topics.STATUS)
        self._clock_pub = (
            topics.publisher(self, topics.CLOCK) if self.mode is RunMode.FAST else None
        )
        topics.subscription(self, topics.COMMAND, self._on_command)
        if self._fast is not None:
            topics.subscription(self, topics.TIMING, self._on_timing)
        topics.server(self, topics.RESET, self._on_reset)
        dt = self.config.publish_dt_s
        if self.mode is RunMode.REALTIME:
            self.create_timer(dt, self._on_tick)
        elif self.mode is RunMode.FAST:
            self._pace = self.create_timer(max(dt / self.time_factor, MIN_POLL_S), self._pump)
            self.create_timer(DEADLINE_POLL_S, self._pump)
        else:
            self.create_timer(self.waiting_republish_s, self._on_waiting_timer)

    # --- episode control ---------------------------------------------------------------------

    def _on_reset(self, req: ResetEpisode.Request, resp: ResetEpisode.Response):
        if req.abort_reason:
            return self._on_abort(req, resp)
        refusal = rosenv.token_refusal(self._run_token, req.run_token)
        if refusal or req.episode == self.episode:
            resp.success = False
            resp.message = refusal or f"episode {req.episode} is the current one"
            self.get_logger().warning(f"refused a reset into episode {req.episode}: {resp.message}")
            return resp
        plant = None
        if req.scenario:
            try:
                scenario = load_scenario(req.scenario)
                plant = plant_for_scenario(self.profile, scenario, config=self.config)
            except Exception as exc:  # noqa: BLE001 - no request may take the simulator down
                resp.success = False
                resp.message = (
                    str(exc)
                    if isinstance(exc, ConfigError)
                    else f"scenario: {type(exc).__name__}: {shown(str(exc), 200)}"
                )
                self.get_logger().warning(f"refused a reset: {resp.message}")
                return resp
        if self.phase in RUNNING:
            self._end_episode(
                Outcome.NOT_FLOWN if self.phase is FlightPhase.WAITING else Outcome.ABORTED,
                f"reset into episode {req.episode} before this one ended",
            )
        if plant is not None:  # the new plant is built: only now is the old one let go
            self.plant.close()
            self.plant, self.scenario = plant, scenario
        s = self.scenario
        self.state = self.plant.reset(s.initial_pos_m, s.initial_vel_m_s, s.target_pos_m)
        self.episode = int(req.episode)
        self.phase = FlightPhase.WAITING
        self._cmd = None
        self._cmd_tick_seen = 0
        self._stale = self._rejected = self._oversize = self._dropped = self._frozen = 0
        self._last_command_t_s = 0.0
        self._guidance = (EpisodeStatus.GUIDANCE_UNKNOWN, "")
        self._shown = None
        self._start_faults()
        if self._fast is not None:
            self._fast.reset_counts()
            self._misses_warned = 0
        self._publish_state()
        self._publish_status(force=True)
        resp.success = True
        resp.message = f"episode {self.episode}: {s.name}, vehicle held at r_0"
        self.get_logger().info(resp.message)
        return resp

    def _on_abort(self, req: ResetEpisode.Request, resp: ResetEpisode.Response):
        """End the current episode from outside, with the request's reason."""
        refusal = rosenv.token_refusal(self._run_token, req.run_token)
        if not refusal and req.episode != self.episode:
            refusal = f"episode {req.episode} is not the current one ({self.episode})"
        if refusal:
            resp.success = False
            resp.message = refusal
            self.get_logger().warning(f"refused to end episode {req.episode}: {refusal}")
            return resp
        if self.phase in RUNNING:
            outcome = Outcome.NOT_FLOWN if self.phase is FlightPhase.WAITING else Outcome.ABORTED
            self._end_episode(outcome, req.abort_reason)
        r = self.plant.outcome
        resp.success = True
        resp.message = f"episode {self.episode}: {r.outcome.label} ({r.reason})"
        return resp

    def _start_faults(self) -> None:
        """The episode's command-age line and fault draws (seeded with the episode)."""
        base = self.latency.sampler(self.latency_seed, self.episode) if self.latency else None
        keep = self.latency.max_age if self.latency else 0
        delay = self.faults.delay
        self._hold = None
        if delay is not None and self.mode is RunMode.REALTIME:
            self._hold = CommandHold(delay)
            delay = None  # realtime: held by time, on top of the machine's own age
        extra = delay_ticks(delay, self.config.publish_hz) if delay is not None else 0
        if base is None and not extra:
            self._delay = None
        else:

            def draw() -> int:
                age = base() if base is not None else 0
                if extra and delay.started(self.state.t_s):
                    age += extra
                return age

            self._delay = DelayLine(draw, keep_ticks=keep + extra)
        drop = self.faults.drop
        self._drop = CommandDrop(drop, self.fault_seed, self.episode) if drop else None

    def _end_episode(self, outcome: Outcome, reason: str) -> None:
        """End the running episode from outside the judge, publish its state and status."""
        self.plant.abort(reason, outcome)
        self.phase = FlightPhase.ENDED
        self._publish_state()
        self._publish_status()

    def _on_command(self, msg: ThrustCommand) -> None:
        if msg.episode != self.episode or self.phase in (FlightPhase.IDLE, FlightPhase.ENDED):
            return
        self._cmd_tick_seen = max(self._cmd_tick_seen, int(msg.tick))
        self._last_command_t_s = self.state.t_s
        problem = command_problem(msg)
        if problem:
            self._rejected += 1
            self._warn(
                "rejected",
                f"refused command {msg.tick}: {problem} ({self._rejected} refused so far)",
            )
            self._pump()
            return
        if self.mode is RunMode.LOCKSTEP and msg.state_tick != self.state.tick:
            return  # lockstep: only the command computed from the current state counts
        if self.phase is FlightPhase.WAITING and not self._release(msg):
            return
        if self._drop is not None and self.phase in IN_FLIGHT and self._drop.drops(self.state.t_s):
            self._dropped += 1  # the plant goes on with the command it has
            if self.mode is RunMode.LOCKSTEP:
                self._advance()
            else:
                self._pump()
            return
        largest_n = oversize_thrust_n(msg, self.profile.thrusters.clip.max_n)
        if largest_n:
            self._oversize += 1
            self._warn(
                "oversize",
                f"command {msg.tick}: thrust {largest_n:g} N above the limit of "
                f"{self.profile.thrusters.clip.max_n:g} N per thruster, clipped "
                f"({self._oversize} oversize so far)",
            )
        if self._hold is not None:
            self._hold.push(self.state.t_s, msg)  # flown once due (_advance)
        else:
            self._cmd = msg
            self._cmd_arrival_t_s = self.state.t_s
        if self._delay is not None:
            self._delay.push(msg.state_tick, msg)
        if self.phase is FlightPhase.WAITING:
            self.phase = FlightPhase.FLYING
            self.get_logger().info(f"episode {self.episode}: released")
        if self.mode is RunMode.LOCKSTEP:
            self._advance()
        else:
            self._pump()

    def _release(self, msg: ThrustCommand) -> bool:
        """The first command of an episode: release the vehicle on the plan it follows, or end
        the episode NOT_FLOWN when the scenario does not fly that plan."""
        status, message = guidance_of(msg)
        self._guidance = (int(msg.guidance_status), message)
        if status is None:
            refusal = f"guidance status {int(msg.guidance_status)} is not a status"
        else:
            refusal = release_refusal(status, message, self.scenario.episode)
        if not refusal:
            return True
        self.get_logger().warning(f"episode {self.episode}: not flown: {refusal}")
        self._end_episode(Outcome.NOT_FLOWN, refusal)
        return False

    def _commands_lost(self) -> bool:
        """In flight with no command for ``command_loss_s``: end the episode COMMANDS_LOST."""
        if self.mode is RunMode.LOCKSTEP or self.command_loss_s <= 0.0:
            return False
        silent_s = self.state.t_s - self._last_command_t_s
        if silent_s <= self.command_loss_s + 1e-9:
            return False
        gone = self._fast is not None and self._fast.absent
        self._end_episode(
            Outcome.COMMANDS_LOST,
            f"no command from the controller for {silent_s * 1e3:.0f} ms"
            + (" (its timing reports stopped too)" if gone else ""),
        )
        return True

    def _on_timing(self, msg: ControlTiming) -> None:
        self._fast.on_report(report_of(msg))
        self._pump()

    # --- ticking ------------------------------------------------------------------------------

    def _on_tick(self) -> None:
        """Realtime: one tick of the wall-clock timer."""
        self.clock_s += self.config.publish_dt_s
        if self.phase is FlightPhase.WAITING:
            self._publish_state()
        elif self.phase in (FlightPhase.FLYING, FlightPhase.TOUCHDOWN):
            self._advance()

    def _pump(self) -> None:
        """Fast mode: move the clock and step as far as the controller's reports allow."""
        fast = self._fast
        if fast is None:
            return
        waiting = False  # for the controller, not for the rate
        for _ in range(MOVES_PER_CALLBACK):
            now_s = time.monotonic()
            action = fast.poll(now_s, self._sim_side())
            if action is None:
                waiting = fast.wake_s is None or fast.wake_s - now_s > DEADLINE_POLL_S
                break
            if action is Action.ADVANCE:
                self.clock_s = fast.advanced(time.monotonic()) * 1e-9
                self._clock_pub.publish(Clock(clock=self._stamp()))
                continue
            fast.ticked()
            if self.phase is FlightPhase.WAITING:
                self._publish_state()
            elif self.phase in (FlightPhase.FLYING, FlightPhase.TOUCHDOWN):
                self._advance()
        if waiting and not self._pace.is_canceled():
            self._pace.cancel()
        elif not waiting and self._pace.is_canceled():
            self._pace.reset()
        period_ns = round(max(self.config.publish_dt_s / fast.factor, MIN_POLL_S) * 1e9)
        if self._pace.timer_period_ns != period_ns:  # the rate outside an episode is lower
            self._pace.timer_period_ns = period_ns
        if fast.misses > self._misses_warned:
            self._misses_warned = fast.misses
            self._warn(
                "deadline",
                f"the controller did not keep up ({fast.last_miss.value}): the clock moved on "
                f"at its wall-clock deadline ({fast.misses} times so far)",
            )

    def _sim_side(self) -> SimSide:
        running = self.phase in RUNNING
        return SimSide(
            running=running,
            episode=self.episode,
            state_tick=int(self.state.tick) if running else None,
            command_tick=self._cmd_tick_seen,
        )

    def _stamp(self) -> Time:
        """The current time on the clock (fast mode: the exact nanoseconds of /clock)."""
        if self._fast is not None:
            ns = self._fast.now_ns
            return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
        return time_msg(self.clock_s)

    def _on_waiting_timer(self) -> None:
        if self.phase is FlightPhase.WAITING:
            self._publish_state()

    def _advance(self) -> None:
        """Apply the current command over one publish tick, step, publish."""
        if self._commands_lost():
            return
        if self._hold is not None:
            due = self._hold.due(self.state.t_s)
            if due is not None:
                self._cmd_arrival_t_s, self._cmd = due
        cmd, timeout_s = self._cmd, self.config.command_timeout_s
        if self._delay is not None:
            cmd = self._delay.pick(self.state.tick)
        stale = cmd is None or (
            self.mode is not RunMode.LOCKSTEP
            and command_expired(self._cmd_arrival_t_s, self.state.t_s, timeout_s)
        )
        if stale:
            self._stale += 1
            self._warn("stale", f"no fresh command: all thrusters off ({self._stale} ticks)")
            upper, lower, cmd_tick = np.zeros(4), np.zeros(4), 0
        else:
            upper, lower, cmd_tick = np.asarray(cmd.upper_n), np.asarray(cmd.lower_n), cmd.tick
        applied = self.plant.apply_command(upper, lower)
        self.state = self.plant.step()
        if self.mode is RunMode.LOCKSTEP:
            self.clock_s += self.config.publish_dt_s
        applied_msg = applied_to_msg(
            applied.upper_n,
            applied.lower_n,
            t_s=self.clock_s,
            tick=self.state.tick - 1,
            episode=self.episode,
            command_tick=cmd_tick,
            stale=stale,
            mass_flow_kg_s=self.profile.propellant.alpha_kg_per_n_s * float(applied.all_n.sum()),
        )
        applied_msg.header.stamp = self._stamp()
        self._applied_pub.publish(applied_msg)
        result = self.plant.outcome
        self.phase = result.phase
        self._publish_state()
        self._publish_status()
        if self.frames_dir is not None and self.state.tick % self.frames_every == 0:
            self._write_frame()

    # --- publishing ---------------------------------------------------------------------------

    def _publish_state(self) -> None:
        state, propellant_kg = self.state, self.plant.propellant_kg
        if (
            self._freeze is not None
            and self.phase in IN_FLIGHT
            and self._shown is not None
            and self._freeze.active(state.t_s)
        ):
            # a stuck navigation solution: the values of the last state before the freeze
            held, propellant_kg = self._shown
            state = replace(held, t_s=state.t_s, tick=state.tick)
            self._frozen += 1
        else:
            self._shown = (state, propellant_kg)
        msg = state_to_msg(state, episode=self.episode, propellant_kg=propellant_kg)
        msg.phase = int(self.phase)
        msg.header.stamp = self._stamp()
        self._state_pub.publish(msg)

    def _publish_status(self, *, force: bool = False) -> None:
        r = self.plant.outcome
        key = (self.episode, int(self.phase), int(r.outcome))
        if not force and key == self._last_status_key:
            return
        self._last_status_key = key
        msg = status_to_msg(
            episode=self.episode,
            phase=self.phase,
            outcome=r.outcome,
            reason=r.reason,
            t_s=self.state.t_s,
            tick=self.state.tick,
            touchdown_speed_m_s=r.touchdown_speed_m_s,
            miss_distance_m=r.miss_3d_m,
            miss_horizontal_m=r.miss_horizontal_m,
            fuel_used_kg=r.propellant_used_kg,
            stale_commands=self._stale,
            rejected_commands=self._rejected,
            oversize_commands=self._oversize,
            **result_status_fields(r),
        )
        msg.clock_deadline_misses = self._fast.misses if self._fast is not None else 0
        msg.guidance_status, msg.guidance_message = self._guidance
        msg.faults = self.faults.spec
        msg.dropped_commands, msg.frozen_states = self._dropped, self._frozen
        msg.header.stamp = self._stamp()
        ended = self.phase is FlightPhase.ENDED
        if ended:  # the episode's last state and thrust reach every reader before its verdict
            self._wait_acked(self._state_pub)
            self._wait_acked(self._applied_pub)
        self._status_pub.publish(msg)
        if ended:
            self._wait_acked(self._status_pub)
            self.get_logger().info(
                f"episode {self.episode}: {r.outcome.name.lower()} ({r.reason}); touchdown "
                f"{r.touchdown_speed_m_s:.3f} m/s, miss {r.miss_3d_m:.3f} m, propellant "
                f"{r.propellant_used_kg:.1f} kg"
            )

    def _wait_acked(self, publisher) -> None:
        """Wait (at most :data:`FINAL_ACK_S`) until every matched reader has acknowledged what
        ``publisher`` sent; say so when one has not."""
        if not publisher.wait_for_all_acked(Duration(nanoseconds=int(FINAL_ACK_S * 1e9))):
            self.get_logger().warning(
                f"episode {self.episode}: not every subscriber of {publisher.topic_name} "
                f"acknowledged its last message within {FINAL_ACK_S:g} s (a node stopped "
                "without leaving the graph?)"
            )

    def _write_frame(self) -> None:
        import matplotlib.image

        folder = self.frames_dir / f"episode_{self.episode:03d}"
        folder.mkdir(parents=True, exist_ok=True)
        rgb = self.plant.render_frame(self.config.render_width_px, self.config.render_height_px)
        matplotlib.image.imsave(folder / f"frame_{self.state.tick:05d}.png", rgb)

    def _warn(self, key: str, text: str) -> None:
        now = self.get_clock().now().nanoseconds * 1e-9
        if now - self._last_warn.get(key, -math.inf) >= WARN_PERIOD_S:
            self._last_warn[key] = now
            self.get_logger().warning(f"episode {self.episode}: {text}")

    def destroy_node(self):
        self.plant.close()
        return super().destroy_node()


def main(args: list[str] | None = None) -> int:
    return run_node(SimNode, "sim_node", args)


if __name__ == "__main__":
    sys.exit(main())
