"""Episodes in one process, without ROS: guidance, controller and plant in lockstep.

The same cores as the node graph in ``lockstep`` mode, called in the same order (the command
computed from state k is held over the step from k to k + 1), so the two give the same episode.
With ``--latency`` the step from k flies the command of an older state instead, drawn by the
simulator's own rule (:mod:`lander_core.latency`, seeded with the episode number), so the effect
of a scheduling disturbance can be studied deterministically. Each episode is analysed by the
code that analyses a recording (:func:`lander_analysis.episode.analyse_episode`). For quick
experiments and regression tests:

    .venv/bin/python -m lander_bringup.offline --scenario table2-6 --profile gfoldlander [--json]
    .venv/bin/python -m lander_bringup.offline --scenario table2-1 --latency fixed:3 --episodes 3

It prints the summary ``run_all.py`` prints (the same analysis of the episode's series); with
``--json``, the verdict, the plan and the analysis figures as JSON.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass, field

import numpy as np

from lander_bringup import quiet_pybullet  # noqa: F401 - first: pybullet's banner silenced
from lander_bringup.summary import print_summary
from lander_control.config import ControllerConfig, load_control_config
from lander_control.controller import LanderController
from lander_control.delay import DelayCompensator
from lander_control.gnc import DEFAULT_GNC, load_gnc
from lander_control.replanning import ReplanScheduler, ReplanSettings, Verdict
from lander_core.latency import DelayLine, LatencyModel
from lander_core.profile import DEFAULT_PROFILE, VehicleProfile, load_profile
from lander_core.scenario import DEFAULT_SCENARIO, Scenario, load_scenario
from lander_core.types import FlightPhase, GuidanceStatus, Outcome, ThrustCommand, VehicleState
from lander_core.validate import ConfigError
from lander_guidance.replan import FlightState, PathService, repeatable
from lander_guidance.search import GuidancePlanner, GuidanceResult
from lander_sim.config import SimConfig
from lander_sim.outcome import EpisodeResult, release_refusal
from lander_sim.plant import LanderPlant, plant_for_scenario

#: Figures of the episode analysis an offline summary carries.
ANALYSIS_KEYS = (
    "t_f_measured_s", "rmse_position_m", "rmse_velocity_m_s", "rmse_attitude", "rmse_mass_kg",
    "rmse_position_m_kdtree", "command_age_p50_ticks", "command_age_p95_ticks",
    "command_age_max_ticks", "command_age_histogram", "rmse_position_m_in_force",
    "rmse_velocity_m_s_in_force", "replan_cpu_mean_ms", "replan_cpu_max_ms", "replan_t_s",
)  # fmt: skip


@dataclass
class _Steps:
    """What one flown episode leaves for the analysis, one entry per step (state 0 first)."""

    states: list[VehicleState] = field(default_factory=list)
    propellant_kg: list[float] = field(default_factory=list)
    wall_ns: list[int] = field(default_factory=list)
    commands: list[ThrustCommand] = field(default_factory=list)  # computed, tick = step + 1
    flown: list[ThrustCommand] = field(default_factory=list)  # requested thrusts flown
    applied: list[ThrustCommand] = field(default_factory=list)  # after the clip rule
    path_ids: list[int] = field(default_factory=list)  # path each command followed


@dataclass
class OfflineEpisode:
    guidance: GuidanceResult
    result: EpisodeResult | None
    states: list[VehicleState] = field(default_factory=list)
    commands: list[ThrustCommand] = field(default_factory=list)  # computed, one per state
    residual_q_n: list[float] = field(default_factory=list)
    wall_time_s: float = 0.0
    not_flown: str = ""  # why the plan was not flown (lander_sim.outcome.release_refusal)
    report: object | None = None  # lander_analysis.episode.EpisodeReport (analyse=True)
    series: object | None = None  # lander_analysis.episode.EpisodeSeries (analyse=True)
    #: in-flight re-planning: the paths that took over (id, start time, path, CPU s), the
    #: re-plans not used (failed or late), the CPU of every re-plan served, s
    replanned: list[tuple[int, float, object, float]] = field(default_factory=list)
    replans_failed: int = 0
    replan_cpu_s: list[float] = field(default_factory=list)
    gate_closed_s: float = math.nan  # episode time re-planning stopped at the gate (NaN: never)

    def summary_row(self) -> dict:
        """The episode as a row of :func:`lander_bringup.summary.print_summary` (the figures of
        the analysis of a recording, computed from this episode's own series; needs
        ``fly(analyse=True)``)."""
        row = self.report.to_dict(json_safe=True)
        verdict = (
            "outcome", "reason", "landed", "touchdown_speed_m_s", "touchdown_vertical_speed_m_s",
            "touchdown_horizontal_speed_m_s", "touchdown_tilt_deg", "max_tilt_in_flight_deg",
            "miss_horizontal_m",
        )  # fmt: skip
        row.update({k: v for k, v in self.summary().items() if k in verdict})
        row.update(mcap="", wall_time_s=self.wall_time_s)
        return row

    def summary(self) -> dict:
        r = self.result
        g = self.guidance
        out = {
            "guidance_status": g.status.label,
            "t_f_guidance_s": g.t_f_s,
            "fuel_planned_kg": g.fuel_kg,
            "wall_time_s": self.wall_time_s,
        }
        if r is None:
            out.update(outcome=Outcome.NOT_FLOWN.label, reason=self.not_flown, landed=False)
        else:
            out.update(
                outcome=r.outcome.name.lower(),
                reason=r.reason,
                landed=r.landed,
                t_s=r.t_s,
                touchdown_speed_m_s=r.touchdown_speed_m_s,
                touchdown_vertical_speed_m_s=r.touchdown_vertical_speed_m_s,
                touchdown_horizontal_speed_m_s=r.touchdown_horizontal_speed_m_s,
                touchdown_tilt_deg=r.touchdown_tilt_deg,
                miss_distance_m=r.miss_3d_m,
                miss_horizontal_m=r.miss_horizontal_m,
                fuel_used_kg=r.propellant_used_kg,
                fuel_used_over_planned=r.propellant_used_kg / g.fuel_kg if g.ok else math.nan,
                max_tilt_deg=r.max_tilt_deg,
                max_tilt_in_flight_deg=r.max_tilt_in_flight_deg,
            )
        out["replans"] = len(self.replanned)
        out["replans_failed"] = self.replans_failed
        if self.residual_q_n:
            out["residual_q_mean_n"] = float(sum(self.residual_q_n) / len(self.residual_q_n))
        if self.report is not None:
            figures = self.report.to_dict()
            out.update({k: figures[k] for k in ANALYSIS_KEYS})
        return {
            k: (None if isinstance(v, float) and not math.isfinite(v) else v)
            for k, v in out.items()
        }


def plan_for(
    scenario: Scenario,
    profile: VehicleProfile,
    state: VehicleState,
    planner: GuidancePlanner | None = None,
) -> GuidanceResult:
    """The guidance path from the released state to the scenario's target."""
    problem = scenario.guidance_problem(
        profile, initial_pos_m=state.pos_world_m, initial_vel_m_s=state.vel_world_m_s
    )
    return (planner or GuidancePlanner()).plan(problem)


class _Replanning:
    """The controller node's re-planning, in-process: the same scheduler decides, the same
    guidance service (:class:`lander_guidance.replan.PathService`) answers, at once, as in
    lockstep (where the controller answers the state a re-plan started from once the new path
    is in)."""

    def __init__(self, scenario, profile, state, controller, service: PathService) -> None:
        self.problem = scenario.guidance_problem(
            profile, initial_pos_m=state.pos_world_m, initial_vel_m_s=state.vel_world_m_s
        )
        self.controller = controller
        self.service = service
        self.settings = ReplanSettings.from_config(controller.config)
        self.scheduler = ReplanScheduler(
            self.settings, target_pos_m=scenario.target_pos_m, descent=scenario.terminal_descent
        )
        self.next_id = 2  # the release plan is path 1

    def before_tick(self, state: VehicleState, out: OfflineEpisode) -> None:
        c = self.controller
        ask = self.scheduler.due_for(c, state)
        if not math.isnan(self.scheduler.gate_passed_s):
            out.gate_closed_s = self.scheduler.gate_passed_s
        if ask is None:
            return
        self.scheduler.sent(ask)
        here = FlightState(state.pos_world_m, state.vel_world_m_s, state.mass_kg)
        served = self.service.replan(self.problem, here, ask.time_to_go_s, ask.thrust_accel_m_s2)
        out.replan_cpu_s.append(served.cpu_time_s)
        path = served.result.path
        verdict = self.scheduler.answered(state.t_s, served.result.ok and path is not None)
        if verdict is Verdict.USED:
            path_id, self.next_id = self.next_id, self.next_id + 1
            c.switch_path(
                path, start_s=ask.t_s, t_now_s=state.t_s, blend_s=self.settings.blend_s,
                path_id=path_id,
            )  # fmt: skip
            out.replanned.append((path_id, ask.t_s, path, served.cpu_time_s))
        out.replans_failed = self.scheduler.counts.not_used


def fly(
    scenario: Scenario,
    profile: VehicleProfile,
    *,
    control: ControllerConfig | None = None,
    sim: SimConfig | None = None,
    planner: GuidancePlanner | None = None,
    keep_states: bool = False,  # also keep every state and computed command
    latency: LatencyModel | None = None,
    latency_seed: int = 0,
    episode: int = 1,
    analyse: bool = False,
    service: PathService | None = None,
) -> OfflineEpisode:
    """Plan and fly one episode; returns the plant's verdict (None when guidance failed).

    ``latency``: the injected command age (drawn with (``latency_seed``, ``episode``));
    ``analyse``: also analyse the episode as a recording would be (``OfflineEpisode.report``).
    With the controller's ``replan_hz`` above 0 it re-plans in flight as the control node does
    (:class:`_Replanning`), through ``service`` (made on ``planner`` when None).
    """
    start = time.perf_counter()
    plant = plant_for_scenario(profile, scenario, config=sim)
    steps = _Steps() if analyse else None
    try:
        state = plant.reset(scenario.initial_pos_m, scenario.initial_vel_m_s, scenario.target_pos_m)
        _keep(steps, state, plant)
        config = control if control is not None else ControllerConfig()
        replanning = config.replan_hz > 0.0
        if replanning:
            service = service or PathService(planner, repeatable())
            problem = scenario.guidance_problem(
                profile, initial_pos_m=state.pos_world_m, initial_vel_m_s=state.vel_world_m_s
            )
            out = OfflineEpisode(service.plan(problem, prepare_replan=True).result, None)
        else:
            out = OfflineEpisode(plan_for(scenario, profile, state, planner), None)
        g = out.guidance
        out.not_flown = release_refusal(g.status, g.reason, scenario.episode)
        if g.path is not None and not out.not_flown:
            controller = LanderController(profile, control, out.guidance.path)
            controller.path_id = 1
            config = controller.config
            replan = (
                _Replanning(scenario, profile, state, controller, service) if replanning else None
            )
            delay = (
                None
                if latency is None
                else DelayLine(latency.sampler(latency_seed, episode), latency.max_age)
            )
            comp = (
                DelayCompensator(config.delay_window_ticks) if config.delay_compensation else None
            )
            while not plant.outcome.ended:
                seen = state
                if comp is not None:
                    comp.state_seen(state)
                    seen = comp.predicted(state)
                if replan is not None:
                    replan.before_tick(state, out)
                cmd = controller.compute(seen, seen.t_s)
                flown = cmd
                if delay is not None:
                    delay.push(cmd.state_tick, cmd)
                    flown = delay.pick(state.tick)
                if comp is not None:  # a command is named by its state's tick here
                    comp.command_sent(cmd.state_tick, seen, controller.last_detail)
                    comp.applied(state.tick, flown.state_tick)
                applied = plant.apply_command(flown.upper_n, flown.lower_n)
                if steps is not None:
                    steps.path_ids.append(controller.path_id)
                    steps.commands.append(cmd)
                    steps.flown.append(flown)
                    steps.applied.append(applied)
                state = plant.step()
                _keep(steps, state, plant)
                out.residual_q_n.append(cmd.residual_q_n)
                if keep_states:
                    out.states.append(state)
                    out.commands.append(cmd)
            out.result = plant.outcome
    finally:
        plant.close()
    out.wall_time_s = time.perf_counter() - start
    if steps is not None and out.result is not None:
        from lander_analysis.episode import analyse_episode

        data = episode_data(steps, out, profile, episode)
        analysis = analyse_episode(data, mcap="")
        out.report, out.series = analysis.report, analysis.series
    return out


def _keep(steps: _Steps | None, state: VehicleState, plant: LanderPlant) -> None:
    if steps is not None:
        steps.states.append(state)
        steps.propellant_kg.append(plant.propellant_kg)
        steps.wall_ns.append(time.perf_counter_ns())


def episode_data(steps: _Steps, episode: OfflineEpisode, profile: VehicleProfile, number: int):
    """The flown episode as the recording of a lockstep run would give it
    (:class:`lander_analysis.recording.EpisodeData`): commands ticked 1, 2, ... as the
    controller node ticks them, the status of the plant's verdict."""
    from lander_analysis.recording import (
        AppliedSeries,
        CommandSeries,
        EpisodeData,
        ServedPath,
        StateSeries,
        StatusRecord,
    )

    s = steps.states
    states = StateSeries(
        t_s=np.array([x.t_s for x in s]),
        tick=np.array([x.tick for x in s], dtype=np.int64),
        pos_world_m=np.array([x.pos_world_m for x in s]).reshape(-1, 3),
        vel_world_m_s=np.array([x.vel_world_m_s for x in s]).reshape(-1, 3),
        q_world_body=np.array([x.q_world_body for x in s]).reshape(-1, 4),
        omega_world_rad_s=np.array([x.omega_world_rad_s for x in s]).reshape(-1, 3),
        mass_kg=np.array([x.mass_kg for x in s]),
        propellant_kg=np.array(steps.propellant_kg),
        foot_contact=np.array([x.foot_contacts for x in s], dtype=bool).reshape(-1, 4),
        phase=np.array([int(x.phase) for x in s], dtype=np.int64),
        log_time_ns=np.array(steps.wall_ns, dtype=np.int64),
    )
    c = steps.commands
    n = len(c)
    tick_of_state = {cmd.state_tick: i + 1 for i, cmd in enumerate(c)}
    commands = CommandSeries(
        tick=np.arange(1, n + 1, dtype=np.int64),
        state_tick=np.array([x.state_tick for x in c], dtype=np.int64),
        upper_n=np.array([x.upper_n for x in c]).reshape(-1, 4),
        lower_n=np.array([x.lower_n for x in c]).reshape(-1, 4),
        residual_q_n=np.array([x.residual_q_n for x in c]),
        t_ref_s=np.array([x.t_ref_s for x in c]),
        thrust_off=np.zeros(n, dtype=bool),
        t_s=np.array([x.t_s for x in c]),
        log_time_ns=np.array(steps.wall_ns[:n], dtype=np.int64),
        attitude_ref=np.array([x.attitude_ref for x in c]).reshape(-1, 4),
        path_id=np.array(steps.path_ids, dtype=np.int64),
    )
    a = steps.applied
    applied = AppliedSeries(
        tick=np.arange(n, dtype=np.int64),
        command_tick=np.array([tick_of_state[x.state_tick] for x in steps.flown], dtype=np.int64),
        stale=np.zeros(n, dtype=bool),
        upper_n=np.array([x.upper_n for x in a]).reshape(-1, 4),
        lower_n=np.array([x.lower_n for x in a]).reshape(-1, 4),
        mass_flow_kg_s=np.array(
            [profile.propellant.alpha_kg_per_n_s * float(x.all_n.sum()) for x in a]
        ),
        t_s=np.array([x.t_s for x in s[:n]]),
        log_time_ns=np.array(steps.wall_ns[1 : n + 1], dtype=np.int64),
    )
    r, g = episode.result, episode.guidance
    status = StatusRecord(
        episode=number,
        phase=FlightPhase.ENDED,
        outcome=r.outcome,
        reason=r.reason,
        t_s=r.t_s,
        tick=int(s[-1].tick),
        touchdown_speed_m_s=r.touchdown_speed_m_s,
        miss_distance_m=r.miss_3d_m,
        miss_horizontal_m=r.miss_horizontal_m,
        fuel_used_kg=r.propellant_used_kg,
        stale_commands=0,
        rejected_commands=0,
        guidance_status=int(g.status),
        guidance_message="" if g.status is GuidanceStatus.OPTIMAL else g.reason,
    )
    return EpisodeData(
        episode=number,
        states=states,
        commands=commands,
        applied=applied,
        path=episode.guidance.path,
        status=status,
        release_log_time_ns=int(steps.wall_ns[1]) if len(steps.wall_ns) > 1 else None,
        paths_in_force={
            path_id: ServedPath(path_id, number, start_s, replan, cpu_s, path)
            for path_id, start_s, path, cpu_s, replan in [
                (1, 0.0, episode.guidance.path, 0.0, False),
                *((i, t, p, cpu, True) for i, t, p, cpu in episode.replanned),
            ]
        },
        replans=len(episode.replanned),
        replans_failed=episode.replans_failed,
        replan_cpu_s=list(episode.replan_cpu_s),
    )


def build_parser() -> argparse.ArgumentParser:
    from lander_bringup.run import add_timing_options

    p = argparse.ArgumentParser(
        prog="python -m lander_bringup.offline", description=__doc__.splitlines()[0]
    )
    p.add_argument("--scenario", default=DEFAULT_SCENARIO)
    p.add_argument(
        "--profile",
        default=None,
        help=f"vehicle profile (default: the scenario's, else {DEFAULT_PROFILE})",
    )
    p.add_argument(
        "--gnc",
        default=DEFAULT_GNC,
        help="GNC selection, a name in config/gnc/ (paper, improved) or a YAML file",
    )
    p.add_argument("--control", default="control", help="controller parameter file or name")
    p.add_argument(
        "-p",
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override one controller parameter (YAML value), e.g. -p allocation_method=slsqp_fuel",
    )
    p.add_argument("--episodes", type=int, default=1, help="episodes to fly (1, 2, ...)")
    add_timing_options(p)
    p.add_argument("--json", action="store_true")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        import yaml

        from lander_bringup.run import resolve_latency

        if args.episodes < 1:
            raise ValueError(f"--episodes must be >= 1, got {args.episodes}")
        scenario = load_scenario(args.scenario).with_time_of_flight(args.tof)
        profile = load_profile(scenario.profile_name(args.profile))
        gnc = load_gnc(args.gnc)
        overrides = {}
        if args.replan_hz is not None:
            overrides["replan_hz"] = float(args.replan_hz)
        for item in args.param:
            name, _, value = item.partition("=")
            overrides[name] = yaml.safe_load(value)
        base = load_control_config(args.control).to_mapping()
        config = gnc.controller_config(profile.name, overrides, base=base)
        scenario = gnc.apply(scenario, config, time_of_flight=args.tof)
        latency = resolve_latency(args.latency, set_name=scenario.name)
    except (ConfigError, ValueError) as exc:
        print(f"offline: {exc}", file=sys.stderr)
        return 2
    if not args.json:
        print(
            f"offline: scenario {scenario.name}, profile {scenario.profile_name(args.profile)}, "
            f"gnc {gnc.name}"
            + (f", re-plan {config.replan_hz:g} Hz" if config.replan_hz > 0.0 else "")
            + f", {args.episodes} episode(s) in lockstep order"
            + (f", injected command age {latency.spec}" if latency is not None else "")
            + ", no ROS",
            flush=True,
        )
    planner = GuidancePlanner()
    service = PathService(planner, repeatable())
    flights, summaries = [], []
    for number in range(1, args.episodes + 1):
        flown = fly(
            scenario,
            profile,
            control=config,
            planner=planner,
            latency=latency,
            latency_seed=args.latency_seed,
            episode=number,
            analyse=True,
            service=service,
        )
        flights.append(flown)
        summaries.append({"episode": number, "gnc": gnc.name, **flown.summary()})
    if args.json:
        print(json.dumps(summaries[0] if len(summaries) == 1 else summaries, indent=2))
    elif any(f.result is None for f in flights):
        failed = next(f for f in flights if f.result is None)
        print(f"offline: not flown: {failed.not_flown}")
    else:
        rows = [{**f.summary_row(), "episode": n} for n, f in enumerate(flights, start=1)]
        print_summary(rows, wall_s=sum(f.wall_time_s for f in flights))
    return 0 if all(s.get("landed") for s in summaries) else 1


if __name__ == "__main__":
    sys.exit(main())
