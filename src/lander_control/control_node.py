"""``control_node``: PD + feedforward + IK estimator + allocation on its own executor.

At each new episode (a ``LanderState`` with a new episode number) it asks ``/lander/plan_path`` for
a path with ``call_async``; once it has both a path and a state it ticks on its own timer
(``rate_hz``, 60 Hz by default) with the latest state and publishes ``/lander/thrust_cmd`` carrying
its tick counter (ctrlCnt) and the simulator tick of the state it used. The simulator's and the
controller's timers are independent, so ordinary DDS timing gives the paper's scheduling
disturbance. In ``lockstep`` mode it answers each state once instead of running a timer.

No path, or a state older than ``stale_state_timeout_s``: all thrusters off and a warning.
Every command carries the status of the plan it follows (``guidance_status``, with the
guidance's message when it is not optimal); after a refused plan request, the all-off command
carries the refusal, so the simulator can end the episode without releasing the vehicle.

After every tick it publishes a timing report on ``/lander/control/timing`` (``ControlTiming``:
when the tick was due, how late it ran, how many ticks its timer dropped). On simulation time
(``use_sim_time``, mode fast) it also reports the first state of an episode, each guidance
answer, and a ``/clock`` message with no tick due when its last report did not say so already,
so the simulator's clock can wait until the controller has done its work for the current
instant (:mod:`lander_sim.fast_clock`); and a tick whose state has not arrived yet (the state of
the latest simulator tick before it, :func:`lander_core.sim_time.expected_state_ns`) waits for
it, so each tick acts on the state it would have had in realtime.

With ``delay_compensation`` the state is predicted forward by the expected command age before
the command is computed (:mod:`lander_control.delay`; the ages come from
``/lander/thrust_applied``).
With ``replan_hz`` above 0 (the improved GNC: 2 Hz) it re-plans in flight
(:mod:`lander_control.replanning` decides when and what to do with an answer): a ``PlanPath``
request with ``replan`` set, from the latest state, sent with ``call_async`` from the tick and
answered in a done-callback, so the timer never waits for the guidance; the new path is blended
in and each command names the path it followed (``ThrustCommand.path_id``). In lockstep the
state a re-plan started from is answered once the answer is in (as the offline runner does); in
fast mode the simulator's clock waits for it like for any guidance request. The timing reports
carry the episode's ``replans`` and ``replans_failed``.

Parameters: ``config/nodes/common.yaml`` (scenario, profile, mode, gnc) and
``config/nodes/control.yaml``; the GNC selection (:mod:`lander_control.gnc`) sets the defaults of
the latter and the guidance options of the plan request.
"""

from __future__ import annotations

import sys
from dataclasses import replace

from builtin_interfaces.msg import Time
from lander_msgs.msg import AppliedThrust, ControlTiming, LanderState
from lander_msgs.srv import PlanPath
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg

from lander_control.config import PARAMETER_FILE, ControllerConfig
from lander_control.controller import LanderController, all_off_command
from lander_control.delay import DelayCompensator
from lander_control.gnc import load_gnc
from lander_control.replanning import ReplanAsk, ReplanScheduler, ReplanSettings, Verdict
from lander_core.problem import GuidanceProblem
from lander_core.sim_time import expected_state_ns, rate_of_states
from lander_core.types import FlightPhase, GuidanceStatus, RunMode
from lander_msgs_py import rosenv, topics
from lander_msgs_py.convert import (
    command_to_msg,
    msg_to_path,
    msg_to_state,
    problem_to_request,
    wrench_to_msg,
)
from lander_msgs_py.node_main import run_node
from lander_msgs_py.params import COMMON_FILE, declare_from_file, declare_values, run_choice

#: Period of the wall-clock retry while the plan service is not discovered yet, s.
PLAN_RETRY_S = 0.1


def plan_request(
    problem: GuidanceProblem, profile_name: str, state, run_token: str = ""
) -> PlanPath.Request:
    """The PlanPath request of the scenario's ``problem`` from the vehicle's state at release."""
    released = replace(
        problem, initial_pos_m=state.pos_world_m, initial_vel_m_s=state.vel_world_m_s
    )
    return problem_to_request(released, profile=profile_name, run_token=run_token)


def replan_request(
    problem: GuidanceProblem,
    profile_name: str,
    state,
    ask: ReplanAsk,
    *,
    episode: int,
    run_token: str = "",
) -> PlanPath.Request:
    """The PlanPath request of a re-plan in flight from ``state`` (``ask``: what the scheduler
    decided)."""
    req = plan_request(problem, profile_name, state, run_token)
    req.replan = True
    req.initial_mass_kg = float(state.mass_kg)
    req.time_to_go_s = float(ask.time_to_go_s)
    req.start_time_s = float(ask.t_s)
    req.episode = int(episode)
    u = ask.thrust_accel_m_s2
    req.initial_thrust_accel.x, req.initial_thrust_accel.y = float(u[0]), float(u[1])
    req.initial_thrust_accel.z = float(u[2])
    return req


def tick_timing(
    now_ns: int, next_due_ns: int, expected_due_ns: int | None, period_ns: int
) -> tuple[int, int]:
    """(due time, ticks dropped before it) of a timer tick that started at ``now_ns``, its
    timer next due at ``next_due_ns``, the tick expected at ``expected_due_ns`` (None: unknown,
    then nothing is taken as dropped). A timer that runs late by more than a period drops the
    ticks it missed and stays on its grid, so the gap to the next due time counts them."""
    if expected_due_ns is None or expected_due_ns > now_ns or period_ns <= 0:
        return next_due_ns - period_ns, 0
    skipped = round((next_due_ns - expected_due_ns) / period_ns) - 1
    return expected_due_ns, max(int(skipped), 0)


class ControlNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__("control_node", **kwargs)
        common = declare_from_file(self, COMMON_FILE, rosenv.RUN_PARAMETERS)
        self._run_token = common.pop(rosenv.RUN_TOKEN_PARAMETER)
        run = run_choice(common, "control")
        self.mode, self.profile_name = run.mode, run.profile_name
        self.gnc = load_gnc(run.gnc)
        defaults = self.gnc.control_parameters(run.profile.name)
        params = declare_values(self, defaults, where=f"{PARAMETER_FILE}.yaml, gnc {run.gnc}")
        self.config = ControllerConfig.from_mapping(params)
        self.scenario = self.gnc.apply(run.scenario, self.config, time_of_flight=run.time_of_flight)
        self.controller = LanderController(run.profile, self.config)
        self._problem = self.scenario.guidance_problem(run.profile)
        problem_to_request(self._problem)  # what a request cannot carry (n_nodes) fails at start

        self._episode = 0
        self._state_msg: LanderState | None = None
        self._state_time = None
        self._answered_tick: int | None = None
        self._plan_future = None
        self._pending_request: PlanPath.Request | None = None
        self._retry_timer = None
        self._wall_clock = Clock(clock_type=ClockType.STEADY_TIME)
        self._tick = 0
        self._warned: set[str] = set()
        self._sim_time = bool(self.get_parameter("use_sim_time").value)
        self._timer = None
        self._next_due_ns: int | None = None  # when the timer is next due (controller's clock)
        self._handled_ns = 0  # every tick due at or before this has run
        self._reported_next_due_ns: int | None = None  # next_due of the latest report
        #: simulation time: the simulator's tick rate (learnt from its states), the previous
        #: state's (clock time, tick), and a tick that waits for its state (its timing)
        self._sim_hz: int | None = None
        self._previous_state: tuple[int, int] | None = None
        self._waiting_tick: tuple[int, int, int] | None = None
        self._requests_sent = self._requests_answered = 0
        self._guidance = (int(GuidanceStatus.ERROR), "no plan yet")  # what commands carry
        self._delay = (
            DelayCompensator(self.config.delay_window_ticks)
            if self.config.delay_compensation
            else None
        )
        settings = ReplanSettings.from_config(self.config)
        self._replan = (
            ReplanScheduler(
                settings,
                target_pos_m=self.scenario.target_pos_m,
                descent=self.scenario.terminal_descent,
            )
            if settings.enabled
            else None
        )

        self._cmd_pub = topics.publisher(self, topics.COMMAND)
        self._wrench_pub = topics.publisher(self, topics.WRENCH)
        self._wrench_detail = None
        self._timing_pub = topics.publisher(self, topics.TIMING)
        self._plan_client = topics.client(self, topics.PLAN_PATH)
        topics.subscription(self, topics.STATE, self._on_state)
        if self._sim_time:
            topics.subscription(self, topics.CLOCK, self._on_clock)
        if self._delay is not None:
            topics.subscription(self, topics.APPLIED, self._on_applied)
        if self.mode is not RunMode.LOCKSTEP:
            self._timer = self.create_timer(self.config.period_s, self._on_timer)

    # --- callbacks ----------------------------------------------------------------------------

    def _on_state(self, msg: LanderState) -> None:
        new_episode = msg.episode != self._episode
        if new_episode:
            self._start_episode(msg)
        self._state_msg = msg
        self._state_time = self.get_clock().now()
        if self._delay is not None:
            self._delay.state_seen(msg_to_state(msg))
        if self.mode is RunMode.LOCKSTEP:
            self._answer_state()
        if self._sim_time:
            self._learn_sim_rate(msg)
            if new_episode:
                self._report(ControlTiming.EVENT_STATE)
            if self._waiting_tick is not None and not self._state_due(self._waiting_tick[0]):
                self._run_tick(*self._waiting_tick)

    def _on_timer(self) -> None:
        now_ns = self.get_clock().now().nanoseconds
        next_due_ns = now_ns + self._timer.time_until_next_call()
        due_ns, skipped = tick_timing(
            now_ns, next_due_ns, self._next_due_ns, self._timer.timer_period_ns
        )
        self._next_due_ns = next_due_ns
        if self._waiting_tick is not None:  # its state never came: it acts on the latest one
            self._run_tick(*self._waiting_tick)
        if self._sim_time and self._state_due(now_ns):
            self._waiting_tick = (now_ns, due_ns, skipped)
            return
        self._run_tick(now_ns, due_ns, skipped)

    def _run_tick(self, now_ns: int, due_ns: int, skipped: int) -> None:
        self._waiting_tick = None
        self._tick_body()
        self._handled_ns = max(self._handled_ns, now_ns)
        self._report(
            ControlTiming.EVENT_TIMER,
            due_ns=due_ns,
            lateness_s=(now_ns - due_ns) * 1e-9,
            skipped=skipped,
        )

    def _learn_sim_rate(self, msg: LanderState) -> None:
        """Simulation time: the simulator's tick rate, from two consecutive states."""
        t_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if self._sim_hz is None and self._previous_state is not None:
            self._sim_hz = rate_of_states(*self._previous_state, t_ns, int(msg.tick))
        self._previous_state = (t_ns, int(msg.tick))

    def _state_due(self, t_ns: int) -> bool:
        """Simulation time: a tick at ``t_ns`` must wait, as the state it acts on (that of the
        simulator's latest tick before it) has not arrived yet while the one of the tick before
        that has: the simulator is stepping on this clock. A state stream that is further
        behind (it stopped, or it is not on this clock) is not waited for."""
        msg = self._state_msg
        if self._sim_hz is None or msg is None or msg.phase == LanderState.PHASE_ENDED:
            return False
        stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        expected_ns = expected_state_ns(t_ns, self._sim_hz)
        return expected_state_ns(expected_ns, self._sim_hz) <= stamp_ns < expected_ns

    def _tick_body(self) -> None:
        msg = self._state_msg
        if msg is None or msg.phase == LanderState.PHASE_ENDED:
            return
        age_s = (self.get_clock().now() - self._state_time).nanoseconds * 1e-9
        if age_s > self.config.stale_state_timeout_s:
            self._warn_once("stale", f"state is {age_s:.3f} s old: all thrusters off")
            self._publish_off(msg)
            return
        self._command(msg)

    def _on_clock(self, msg: ClockMsg) -> None:
        """Simulation time: a /clock message with no tick due is done with at once (a tick due
        reports at its end)."""
        if self._timer is None:
            return
        t_ns = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec
        next_due_ns = self.get_clock().now().nanoseconds + self._timer.time_until_next_call()
        if next_due_ns > t_ns:
            self._handled_ns = max(self._handled_ns, t_ns)
            if next_due_ns != self._reported_next_due_ns:  # else the simulator knows already
                self._report(ControlTiming.EVENT_CLOCK)

    def _on_applied(self, msg: AppliedThrust) -> None:
        if msg.episode == self._episode and msg.command_tick > 0:
            self._delay.applied(msg.tick, msg.command_tick)

    def _answer_state(self) -> None:
        msg = self._state_msg
        if msg is None or msg.phase == LanderState.PHASE_ENDED or msg.tick == self._answered_tick:
            return
        if self._command(msg):
            self._answered_tick = msg.tick
            now_ns = self.get_clock().now().nanoseconds
            self._report(ControlTiming.EVENT_TIMER, due_ns=now_ns)

    # --- episode and commands -----------------------------------------------------------------

    def _start_episode(self, msg: LanderState) -> None:
        self._episode = msg.episode
        self._answered_tick = None
        self._tick = 0
        self._warned.clear()
        self.controller.reset(None)
        self._guidance = (int(GuidanceStatus.ERROR), "no plan yet")
        if self._delay is not None:
            self._delay.reset()
        self._pending_request = plan_request(
            self._problem, self.profile_name, msg_to_state(msg), self._run_token
        )
        self._pending_request.episode = int(msg.episode)
        self._pending_request.prepare_replan = self._replan is not None
        if self._replan is not None:
            self._replan.reset()
        self._requests_sent, self._requests_answered = 1, 0
        self._send_plan_request()

    def _send_plan_request(self) -> None:
        """Send the pending request once the service is there (a request sent before the
        service is discovered would be lost); until then a wall timer retries."""
        if self._pending_request is None:
            return
        if not self._plan_client.service_is_ready():
            if self._retry_timer is None:
                self.get_logger().info(f"waiting for {topics.PLAN_PATH.name}")
                self._retry_timer = self.create_timer(
                    PLAN_RETRY_S, self._send_plan_request, clock=self._wall_clock
                )
            return
        if self._retry_timer is not None:
            self.destroy_timer(self._retry_timer)
            self._retry_timer = None
        request, self._pending_request = self._pending_request, None
        episode = self._episode
        self._plan_future = self._plan_client.call_async(request)
        self._plan_future.add_done_callback(lambda f: self._on_plan(f, episode))

    def _on_plan(self, future, episode: int) -> None:
        if episode != self._episode:
            return
        self._requests_answered += 1
        if self._sim_time:
            self._report(ControlTiming.EVENT_PLAN)
        try:
            resp = future.result()
        except Exception as exc:  # noqa: BLE001 - a transport error: fly without a path
            self.get_logger().error(f"plan request failed: {exc}")
            resp = None
        if resp is None or not resp.success:
            reason = resp.message if resp is not None else "no response"
            status = int(resp.status) if resp is not None else int(GuidanceStatus.ERROR)
            self._guidance = (status, reason)
            self.get_logger().error(
                f"episode {episode}: no guidance path ({reason}); thrusters stay off"
            )
            self._publish_off(self._state_msg, force=True)
            return
        path = msg_to_path(resp.path)
        optimal = path.status is GuidanceStatus.OPTIMAL
        self._guidance = (int(path.status), "" if optimal else resp.message or path.message)
        self.controller.reset(path, path_id=int(resp.path.path_id))
        self.get_logger().info(
            f"episode {episode}: path t_f {path.t_f_s:.2f} s, "
            f"{path.n_nodes} nodes, fuel {path.fuel_kg:.1f} kg"
        )
        if self.mode is RunMode.LOCKSTEP:
            self._answer_state()

    # --- re-planning ----------------------------------------------------------------------------

    def _maybe_replan(self, msg: LanderState, state) -> bool:
        """Send a re-plan from ``state`` if one is due (never waits); True when one was sent."""
        c = self.controller
        if msg.phase != LanderState.PHASE_FLYING or not self._plan_client.service_is_ready():
            return False
        ask = self._replan.due_for(c, state)
        if ask is None:
            return False
        request = replan_request(
            self._problem, self.profile_name, state, ask, episode=self._episode,
            run_token=self._run_token,
        )  # fmt: skip
        self._replan.sent(ask)
        self._requests_sent += 1
        episode = self._episode
        future = self._plan_client.call_async(request)
        future.add_done_callback(lambda f: self._on_replan(f, episode, ask))
        return True

    def _on_replan(self, future, episode: int, ask: ReplanAsk) -> None:
        if episode != self._episode:
            return  # an answer for an episode that is over
        self._requests_answered += 1
        try:
            resp = future.result()
        except Exception as exc:  # noqa: BLE001 - a transport error: the path in force stays
            self.get_logger().warning(f"re-plan request failed: {exc}")
            resp = None
        ok = resp is not None and resp.success
        now_s = self._state_msg.t_s if self._state_msg is not None else ask.t_s
        verdict = self._replan.answered(now_s, ok)
        if verdict is Verdict.USED:
            self.controller.switch_path(
                msg_to_path(resp.path), start_s=ask.t_s, t_now_s=now_s,
                blend_s=self._replan.settings.blend_s, path_id=int(resp.path.path_id),
            )  # fmt: skip
        elif verdict is Verdict.LATE:
            self.get_logger().info(
                f"episode {episode}: re-plan from t {ask.t_s:.2f} s answered at {now_s:.2f} s, "
                "past its deadline: the path in force stays"
            )
        else:
            reason = resp.message if resp is not None else "no response"
            self.get_logger().info(
                f"episode {episode}: re-plan from t {ask.t_s:.2f} s failed ({reason}): the path "
                "in force stays"
            )
        if self._sim_time:
            self._report(ControlTiming.EVENT_PLAN)
        if self.mode is RunMode.LOCKSTEP:
            self._answer_state()

    # --- commands -----------------------------------------------------------------------------

    def _command(self, msg: LanderState) -> bool:
        """Publish the command for ``msg``; False when there is no path yet (or, in lockstep,
        while the re-plan sent from it is outstanding)."""
        if not self.controller.has_path:
            if msg.phase != LanderState.PHASE_WAITING:
                self._warn_once("no_path", "no guidance path: all thrusters off")
                self._publish_off(msg)
            return False
        state = msg_to_state(msg)
        if self._replan is not None:
            if self._replan.pending is None:
                sent = self._maybe_replan(msg, state)
                if sent and self.mode is RunMode.LOCKSTEP:
                    return False  # answered when the re-plan is in (_on_replan)
            elif self.mode is RunMode.LOCKSTEP and self._replan.pending.t_s == state.t_s:
                return False
        if self._delay is not None:
            state = self._delay.predicted(state)
        self._tick += 1
        cmd = self.controller.compute(state, state.t_s)
        out = command_to_msg(cmd, episode=self._episode, stamp_s=0.0)
        out.tick = self._tick
        out.guidance_status, out.guidance_message = self._guidance
        out.path_id = self.controller.path_id
        if self._delay is not None:
            self._delay.command_sent(self._tick, state, self.controller.last_detail)
        out.header.stamp = self.get_clock().now().to_msg()
        self._cmd_pub.publish(out)
        detail = self.controller.last_detail
        if detail is not None and detail is not self._wrench_detail:  # this tick computed one
            self._wrench_detail = detail
            w = detail.wrench
            self._wrench_pub.publish(
                wrench_to_msg(w.force_body_n, w.torque_body_n_m, stamp=out.header.stamp)
            )
        return True

    def _report(
        self, event: int, *, due_ns: int = 0, lateness_s: float = 0.0, skipped: int = 0
    ) -> None:
        """Publish a timing report (see the module docstring)."""
        out = ControlTiming(event=event, mode=self.mode.value, skipped=int(skipped))
        now = self.get_clock().now()
        out.header.stamp = now.to_msg()
        state = self._state_msg
        if state is not None:
            out.episode, out.state_tick = state.episode, state.tick
        out.command_tick = self._tick
        out.period_s = self.config.period_s
        out.due = _time(due_ns)
        out.lateness_s = float(lateness_s)
        out.handled_until = _time(self._handled_ns)
        if self._timer is not None:
            self._reported_next_due_ns = now.nanoseconds + self._timer.time_until_next_call()
            out.next_due = _time(self._reported_next_due_ns)
        out.requests_sent, out.requests_answered = self._requests_sent, self._requests_answered
        if self._replan is not None:
            out.replans = self._replan.counts.used
            out.replans_failed = self._replan.counts.not_used
        self._timing_pub.publish(out)

    def _publish_off(self, msg: LanderState | None, *, force: bool = False) -> None:
        if msg is None or (msg.phase == FlightPhase.WAITING and not force):
            return
        self._tick += 1
        cmd = all_off_command(t_s=msg.t_s, state_tick=msg.tick, tick=self._tick)
        out = command_to_msg(cmd, episode=self._episode, thrust_off=True)
        out.guidance_status, out.guidance_message = self._guidance
        out.header.stamp = self.get_clock().now().to_msg()
        self._cmd_pub.publish(out)

    def _warn_once(self, key: str, text: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            self.get_logger().warning(f"episode {self._episode}: {text}")


def _time(ns: int) -> Time:
    ns = max(int(ns), 0)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def main(args: list[str] | None = None) -> int:
    return run_node(ControlNode, "control_node", args)


if __name__ == "__main__":
    sys.exit(main())
