"""The analysis of one recorded episode: tracking RMSEs, scheduling correlations, outcome.

Everything is computed from the episode's recorded series alone, in these steps:

1. the verdict (outcome, touchdown speed, miss, propellant used, the guidance status the vehicle
   was released on, the faults injected and their counts) from the episode status, and the plan
   (its propellant and t_f) from the guidance path;
2. the flight window [release, measured t_f], where release is the first state in flight and
   measured t_f the time of the first state with a foot contact or phase TOUCHDOWN (the whole
   flight when the vehicle never touched down; t_f is then NaN);
3. on the states of that window: the attitude error (quaternion distance to the attitude
   reference q_ref and the rotation angle of q_ref^-1 q in degrees) and the mass rate
   (differences of state mass over differences of state ``t_s``); q_ref at a state is the one
   of the latest command computed from a state up to it (:func:`attitude_reference_at`):
   upright for the paper's GNC and for recordings whose commands carry none;
4. RMSEs of position, velocity, mass and mass rate against the time-indexed reference (the path
   interpolated at each state's ``t_s``; the headline fields) and against the KD-tree reference
   (the paper's way, found by the controller's own rule,
   :func:`lander_analysis.metrics.kdtree_reference`; fields ending in ``_kdtree``). The
   reference is the episode's first plan; with re-planning in flight the position and velocity
   RMSEs are also taken against the path in force (the path the command computed from each
   state followed, at the state's time on that path's clock; fields ending in ``_in_force``,
   equal to the first plan's when nothing was re-planned), and the re-plans are counted with
   the guidance's CPU per re-plan;
5. on the simulator's ticks (the applied-thrust stream, sim ticks up to the touchdown tick): the
   scheduling series T, |Q| of the command applied at each tick, the attitude error and the
   mass-rate ratio m_dot / m_dot_ref (time-indexed);
6. the five Pearson correlations of the paper's Table 2 between those tick series. A
   correlation with a constant series is undefined: it is NaN (``null`` in JSON) and a note says
   which series was constant;
7. the scheduling disturbance on the same ticks (:mod:`lander_analysis.timing`): the command-age
   distribution, the controller's deadline misses, the simulator's clock deadline misses (fast
   mode), the effective rate and, in realtime, the simulator's lateness behind the wall clock.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from lander_analysis import metrics, timing
from lander_analysis.recording import CommandSeries, EpisodeData, StateSeries, StatusRecord
from lander_core.types import GuidancePath, GuidanceStatus, Outcome, RunMode

NAN = math.nan

#: The Table 2 correlations: report field -> (first series, second series) on the sim ticks.
CORRELATIONS = {
    "pr_sched_attitude": ("T", "attitude error"),
    "pr_sched_mass_rate": ("T", "m_dot/m_dot_ref"),
    "pr_q_attitude": ("|Q|", "attitude error"),
    "pr_q_mass_rate": ("|Q|", "m_dot/m_dot_ref"),
    "pr_q_sched": ("|Q|", "T"),
}


@dataclass
class EpisodeReport:
    """The numbers of one episode. Floats are NaN where undefined (see ``notes``)."""

    episode: int
    outcome: str = "none"
    reason: str = ""
    landed: bool = False
    guidance_status: str = ""  # the plan's status at release ("": not recorded or no release)
    guidance_reason: str = ""  # the guidance's message when the status is not optimal
    touchdown_speed_m_s: float = NAN
    miss_distance_m: float = NAN
    fuel_used_kg: float = NAN
    fuel_planned_kg: float = NAN
    t_f_guidance_s: float = NAN
    t_f_measured_s: float = NAN
    rmse_position_m: float = NAN
    rmse_velocity_m_s: float = NAN
    rmse_attitude: float = NAN
    rmse_attitude_deg: float = NAN
    rmse_mass_kg: float = NAN
    rmse_mass_rate_kg_s: float = NAN
    rmse_position_m_kdtree: float = NAN
    rmse_velocity_m_s_kdtree: float = NAN
    rmse_attitude_kdtree: float = NAN
    rmse_attitude_deg_kdtree: float = NAN
    rmse_mass_kg_kdtree: float = NAN
    rmse_mass_rate_kg_s_kdtree: float = NAN
    pr_sched_attitude: float = NAN
    pr_sched_mass_rate: float = NAN
    pr_q_attitude: float = NAN
    pr_q_mass_rate: float = NAN
    pr_q_sched: float = NAN
    mcap: str = ""
    n_states: int = 0
    n_commands: int = 0
    n_applied: int = 0
    stale_ticks: int = 0
    faults: str = ""  # faults injected by the simulator (lander_core.faults spelling)
    dropped_commands: int = 0  # by the drop-commands fault
    frozen_states: int = 0  # by the freeze-state fault
    mode: str = ""  # the run mode the controller's timing reports name ("": not recorded)
    command_age_p50_ticks: float = NAN
    command_age_p95_ticks: float = NAN
    command_age_max_ticks: float = NAN
    command_age_p50_ms: float = NAN
    command_age_p95_ms: float = NAN
    command_age_max_ms: float = NAN
    command_age_histogram: dict[int, int] = field(default_factory=dict)  # age (ticks) -> steps
    deadline_misses: int | None = None  # control ticks dropped (None: not recorded)
    clock_deadline_misses: int | None = None  # fast mode: clock moved on at the deadline
    effective_rate: float = NAN  # simulated s per wall s over the flight
    sim_lateness_s: float = NAN  # realtime: wall minus simulated time over the flight
    #: in-flight re-planning: RMSEs against the path in force (the first plan's without
    #: re-plans), re-plans that took over and that did not (None: not recorded), guidance CPU
    rmse_position_m_in_force: float = NAN
    rmse_velocity_m_s_in_force: float = NAN
    replans: int | None = None
    replans_failed: int | None = None
    replan_cpu_mean_ms: float = NAN
    replan_cpu_max_ms: float = NAN
    replan_t_s: list[float] = field(default_factory=list)  # episode times a new path took over
    figure: str = ""
    notes: list[str] = field(default_factory=list)

    def to_dict(self, *, json_safe: bool = False) -> dict:
        """The report as a dict; with ``json_safe`` NaN and infinities become ``None``."""
        out = asdict(self)
        if json_safe:
            for key, value in out.items():
                if isinstance(value, float) and not math.isfinite(value):
                    out[key] = None
        return out


@dataclass
class EpisodeSeries:
    """The aligned series behind a report, for the figures."""

    t_s: np.ndarray
    pos_world_m: np.ndarray
    vel_world_m_s: np.ndarray
    mass_kg: np.ndarray
    pos_ref_m: np.ndarray
    vel_ref_m_s: np.ndarray
    mass_ref_kg: np.ndarray
    pos_ref_kdtree_m: np.ndarray
    t_mass_rate_s: np.ndarray
    mass_rate_kg_s: np.ndarray
    mass_rate_ref_kg_s: np.ndarray
    attitude_error_deg: np.ndarray
    attitude_distance: np.ndarray
    applied_t_s: np.ndarray
    applied_upper_n: np.ndarray
    applied_lower_n: np.ndarray
    tick_ratio: np.ndarray
    sched: np.ndarray  # T at each applied tick (NaN at the first)
    residual_q_n: np.ndarray  # |Q| at each applied tick
    command_age_ticks: np.ndarray  # age of the command applied at each tick (NaN: none)
    path_pos_m: np.ndarray | None
    t_f_measured_s: float
    whole: WholeEpisode | None = None
    replan_t_s: np.ndarray = field(default_factory=lambda: np.zeros(0))  # a new path took over


@dataclass
class WholeEpisode:
    """The flown series from release to the episode's last recorded state (past touchdown too,
    so a failure after it shows), for the figures; the analysis itself keeps to the window."""

    t_s: np.ndarray
    pos_world_m: np.ndarray
    vel_world_m_s: np.ndarray
    mass_kg: np.ndarray
    attitude_error_deg: np.ndarray
    applied_t_s: np.ndarray
    applied_upper_n: np.ndarray
    applied_lower_n: np.ndarray

    @property
    def end_s(self) -> float:
        ends = [a[-1] for a in (self.t_s, self.applied_t_s) if a.size]
        return float(max(ends)) if ends else math.nan


@dataclass
class EpisodeAnalysis:
    report: EpisodeReport
    series: EpisodeSeries


@dataclass
class _Flight:
    """The states of the flight window (step 2) and what step 3 derives from them."""

    t_f_s: float
    t_s: np.ndarray
    tick: np.ndarray
    pos_world_m: np.ndarray
    vel_world_m_s: np.ndarray
    mass_kg: np.ndarray
    q_world_body: np.ndarray
    attitude_distance: np.ndarray = field(default_factory=lambda: np.zeros(0))
    attitude_error_deg: np.ndarray = field(default_factory=lambda: np.zeros(0))
    t_mass_rate_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    mass_rate_kg_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    #: index of the later state of each interval the mass rate keeps (``t_s`` increasing)
    later: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))


@dataclass
class _Reference:
    """The plan at the flight's states (step 4); NaN where there is no path."""

    pos_m: np.ndarray
    vel_m_s: np.ndarray
    mass_kg: np.ndarray
    mass_rate_kg_s: np.ndarray
    pos_kdtree_m: np.ndarray


@dataclass
class _Ticks:
    """The simulator's ticks from release to touchdown (step 5)."""

    keep: np.ndarray  # which applied-thrust records are kept
    tick: np.ndarray
    command_tick: np.ndarray
    command_age: np.ndarray  # ticks (NaN: no command)
    #: the four tick series the correlations are taken between, by the names of CORRELATIONS
    named: dict[str, np.ndarray]


def _read_verdict(rep: EpisodeReport, status: StatusRecord | None) -> None:
    """Step 1a: the simulator's verdict."""
    if status is None:
        rep.notes.append("no episode status recorded")
        return
    rep.outcome = status.outcome.name.lower()
    rep.reason = status.reason
    rep.landed = status.outcome == Outcome.LANDED
    rep.touchdown_speed_m_s = status.touchdown_speed_m_s
    rep.miss_distance_m = status.miss_distance_m
    rep.fuel_used_kg = status.fuel_used_kg
    if status.guidance_status is not None:
        rep.guidance_status = GuidanceStatus(status.guidance_status).label
    rep.guidance_reason = status.guidance_message
    rep.faults = status.faults
    rep.dropped_commands, rep.frozen_states = status.dropped_commands, status.frozen_states


def _read_plan(rep: EpisodeReport, path: GuidancePath | None, after_release: bool) -> None:
    """Step 1b: what the guidance planned."""
    if path is None:
        rep.notes.append("no guidance path received before release: no reference")
        return
    rep.fuel_planned_kg = path.fuel_kg
    rep.t_f_guidance_s = path.t_f_s
    if after_release:
        rep.notes.append(
            "guidance path recorded only after release (recorder joined "
            "late): using the first one received after it"
        )


def _flight_window(rep: EpisodeReport, s: StateSeries) -> _Flight:
    """Step 2: the states from release to the measured touchdown."""
    flight = metrics.flight_mask(s.phase) & (s.t_s >= 0.0)
    if not flight.any():
        rep.notes.append("the vehicle was never released: no flight to analyse")
    t_f = metrics.touchdown_time(s.t_s[flight], s.phase[flight], s.foot_contact[flight])
    rep.t_f_measured_s = t_f
    window = flight & (s.t_s <= t_f) if math.isfinite(t_f) else flight
    if not math.isfinite(t_f):
        rep.notes.append("never touched down: window is the whole flight, t_f measured is NaN")
    return _Flight(
        t_f_s=t_f,
        t_s=s.t_s[window],
        tick=s.tick[window],
        pos_world_m=s.pos_world_m[window],
        vel_world_m_s=s.vel_world_m_s[window],
        mass_kg=s.mass_kg[window],
        q_world_body=s.q_world_body[window],
    )


def attitude_reference_at(commands: CommandSeries, state_tick: np.ndarray) -> np.ndarray:
    """The attitude reference in force at each simulator tick ((N,) -> (N, 4)): the q_ref of the
    latest command computed from a state of that tick or an earlier one; upright before the
    first command and for commands that carry none."""
    upright = np.tile(metrics.ATTITUDE_REFERENCE, (len(state_tick), 1))
    q_ref = commands.attitude_ref
    if q_ref is None or not len(commands) or not len(state_tick):
        return upright
    order = np.argsort(commands.state_tick, kind="stable")
    ticks, q_ref = commands.state_tick[order], q_ref[order]
    latest = np.searchsorted(ticks, state_tick, side="right") - 1
    known = latest >= 0
    upright[known] = q_ref[latest[known]]
    return upright


def _attitude_and_mass_rate(rep: EpisodeReport, f: _Flight, commands: CommandSeries) -> None:
    """Step 3: attitude error against the controller's attitude reference, and the flown mass
    rate."""
    q = f.q_world_body
    q_ref = attitude_reference_at(commands, f.tick)
    f.attitude_distance = metrics.quaternion_distance(q, q_ref)
    f.attitude_error_deg = metrics.attitude_error_deg(q, q_ref) if q.shape[0] else np.zeros(0)
    # the attitude reference is the controller's whichever way the path point is found
    rep.rmse_attitude = rep.rmse_attitude_kdtree = metrics.rmse(f.attitude_distance)
    rep.rmse_attitude_deg = rep.rmse_attitude_deg_kdtree = metrics.rmse(f.attitude_error_deg)
    f.t_mass_rate_s, f.mass_rate_kg_s = metrics.mass_rate(f.t_s, f.mass_kg)
    f.later = np.flatnonzero(np.diff(f.t_s) > 0.0) + 1


def _tracking(rep: EpisodeReport, f: _Flight, path: GuidancePath | None) -> _Reference:
    """Step 4: the time-indexed and KD-tree references and the RMSEs against them."""
    nan_3 = np.full_like(f.pos_world_m, np.nan)
    ref = _Reference(
        pos_m=nan_3,
        vel_m_s=nan_3,
        mass_kg=np.full_like(f.mass_kg, np.nan),
        mass_rate_kg_s=np.full_like(f.mass_rate_kg_s, np.nan),
        pos_kdtree_m=nan_3,
    )
    if path is None or not f.t_s.size:
        return ref
    pos, vel, mass, t = f.pos_world_m, f.vel_world_m_s, f.mass_kg, f.t_s
    ref.pos_m = metrics.interpolate(path.t_s, path.pos_world_m, t)
    ref.vel_m_s = metrics.interpolate(path.t_s, path.vel_world_m_s, t)
    ref.mass_kg = metrics.interpolate(path.t_s, path.mass_kg, t)
    _, ref.mass_rate_kg_s = metrics.mass_rate(t, ref.mass_kg)
    rep.rmse_position_m = metrics.rmse(pos - ref.pos_m)
    rep.rmse_velocity_m_s = metrics.rmse(vel - ref.vel_m_s)
    rep.rmse_mass_kg = metrics.rmse(mass - ref.mass_kg)
    rep.rmse_mass_rate_kg_s = metrics.rmse(f.mass_rate_kg_s - ref.mass_rate_kg_s)
    kd = metrics.kdtree_reference(path, pos, t)
    ref.pos_kdtree_m = kd.pos_world_m
    rep.rmse_position_m_kdtree = metrics.rmse(pos - ref.pos_kdtree_m)
    rep.rmse_velocity_m_s_kdtree = metrics.rmse(vel - kd.vel_world_m_s)
    rep.rmse_mass_kg_kdtree = metrics.rmse(mass - kd.mass_kg)
    rep.rmse_mass_rate_kg_s_kdtree = metrics.rmse(f.mass_rate_kg_s - kd.mass_rate_kg_s[f.later])
    return ref


def _in_force(rep: EpisodeReport, data: EpisodeData, f: _Flight) -> None:
    """Step 4b: the RMSEs against the path in force, and the re-plans."""
    rep.replans, rep.replans_failed = data.replans, data.replans_failed
    cpu = np.asarray(data.replan_cpu_s, dtype=float)
    if cpu.size:
        rep.replan_cpu_mean_ms = float(np.mean(cpu)) * 1e3
        rep.replan_cpu_max_ms = float(np.max(cpu)) * 1e3
    c = data.commands
    served = data.paths_in_force
    if not served or not len(c) or not f.t_s.size:
        return
    ids = metrics.latest_at(f.tick, c.state_tick, c.path_id)  # the command of each state
    first = min(served)
    ids = np.where(np.isfinite(ids) & np.isin(ids, list(served)), ids, first).astype(np.int64)
    pos_ref = np.full_like(f.pos_world_m, np.nan)
    vel_ref = np.full_like(f.vel_world_m_s, np.nan)
    for path_id in np.unique(ids):
        item = served[int(path_id)]
        rows = ids == path_id
        t_local = f.t_s[rows] - item.start_s
        pos_ref[rows] = metrics.interpolate(item.path.t_s, item.path.pos_world_m, t_local)
        vel_ref[rows] = metrics.interpolate(item.path.t_s, item.path.vel_world_m_s, t_local)
    rep.rmse_position_m_in_force = metrics.rmse(f.pos_world_m - pos_ref)
    rep.rmse_velocity_m_s_in_force = metrics.rmse(f.vel_world_m_s - vel_ref)
    switch = np.flatnonzero(np.diff(c.path_id) != 0) + 1
    switch = switch[(c.path_id[switch] > 0) & (c.path_id[switch - 1] > 0)]  # release excluded
    rep.replan_t_s = [float(x) for x in np.interp(
        c.state_tick[switch], data.states.tick, data.states.t_s
    )] if len(data.states) else []  # fmt: skip


def _on_sim_ticks(rep: EpisodeReport, data: EpisodeData, f: _Flight, ref: _Reference) -> _Ticks:
    """Step 5: the series of the correlations, one value per applied simulator tick."""
    a = data.applied
    keep = a.tick >= 0
    if math.isfinite(f.t_f_s) and f.tick.size:
        keep &= a.tick <= f.tick[-1]
    tick, command_tick = a.tick[keep], a.command_tick[keep]
    rep.stale_ticks = int(np.count_nonzero(a.stale[keep]))
    sched = np.full(tick.shape, np.nan)
    pairs, t_values = metrics.scheduling_series(tick, command_tick)
    sched[pairs] = t_values
    c = data.commands
    q_abs = metrics.latest_at(command_tick, c.tick, c.residual_q_n)
    q_abs[command_tick <= 0] = np.nan
    attitude = np.full(tick.shape, np.nan)
    mass_rate_ratio = np.full(tick.shape, np.nan)
    if f.tick.size >= 1 and tick.size:
        inside = (tick >= f.tick[0]) & (tick <= f.tick[-1])
        attitude[inside] = np.interp(tick[inside], f.tick, f.attitude_distance)
    later = f.later
    if later.size >= 1 and tick.size:
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(
                np.abs(ref.mass_rate_kg_s) > 1e-12, f.mass_rate_kg_s / ref.mass_rate_kg_s, np.nan
            )
        tick_mid = 0.5 * (f.tick[later] + f.tick[later - 1])
        inside = (tick >= tick_mid[0]) & (tick <= tick_mid[-1])
        finite = np.isfinite(ratio)
        if np.count_nonzero(finite):
            mass_rate_ratio[inside] = np.interp(tick[inside], tick_mid[finite], ratio[finite])
    named = {
        "T": sched,
        "|Q|": q_abs,
        "attitude error": attitude,
        "m_dot/m_dot_ref": mass_rate_ratio,
    }
    ages = timing.command_ages(tick, command_tick, c.tick, c.state_tick)
    return _Ticks(keep=keep, tick=tick, command_tick=command_tick, command_age=ages, named=named)


def _correlations(rep: EpisodeReport, named: dict[str, np.ndarray]) -> None:
    """Step 6: the Table 2 correlations, with a note for each undefined one."""
    for key, (x, y) in CORRELATIONS.items():
        value = metrics.pearson(named[x], named[y])
        setattr(rep, key, value)
        if math.isnan(value):
            both = np.isfinite(named[x]) & np.isfinite(named[y])
            constant = [n for n in (x, y) if metrics.is_constant(named[n][both])]
            why = (
                f"{' and '.join(constant)} constant"
                if constant and both.sum() >= 2
                else "fewer than two samples"
            )
            rep.notes.append(f"{key} undefined ({why})")


def _scheduling(rep: EpisodeReport, data: EpisodeData, f: _Flight, ticks: _Ticks) -> None:
    """Step 7: command age, deadline misses, effective rate and lateness."""
    s = data.states
    flying = s.tick > 0
    ages = timing.age_figures(
        ticks.command_age, timing.tick_period_s(s.tick[flying], s.t_s[flying])
    )
    rep.command_age_p50_ticks, rep.command_age_p95_ticks = ages.p50_ticks, ages.p95_ticks
    rep.command_age_max_ticks = ages.max_ticks
    rep.command_age_p50_ms, rep.command_age_p95_ms = ages.p50_ms, ages.p95_ms
    rep.command_age_max_ms = ages.max_ms
    rep.command_age_histogram = ages.histogram
    tm = data.timing
    mode = timing.recorded_mode(tm.mode)
    rep.mode = mode.value if mode is not None else ""
    if len(tm):
        last = int(f.tick[-1]) if math.isfinite(f.t_f_s) and f.tick.size else None
        rep.deadline_misses = timing.deadline_misses(
            tm.event, tm.skipped, tm.command_tick, tm.state_tick, last
        )
    else:
        rep.notes.append("no controller timing reports recorded: deadline misses unknown")
    if data.status is not None:
        rep.clock_deadline_misses = data.status.clock_deadline_misses
    window = metrics.flight_mask(s.phase) & np.isin(s.tick, f.tick)
    wall_s, sim_s = timing.wall_and_sim_span_s(s.log_time_ns[window], s.t_s[window])
    if math.isfinite(wall_s) and wall_s > 0.0:
        rep.effective_rate = sim_s / wall_s
    if mode is RunMode.REALTIME:
        rep.sim_lateness_s = wall_s - sim_s


def _episode_time(states, ticks: np.ndarray, stamps_s: np.ndarray) -> np.ndarray:
    """Episode time of simulator ticks, from the states' (tick, t_s) pairs; the header stamps
    (simulation clock since the simulator started) only where no state says."""
    flying = states.tick > 0
    if np.count_nonzero(flying) < 2:
        return stamps_s
    return np.interp(ticks, states.tick[flying], states.t_s[flying])


def _whole(data: EpisodeData) -> WholeEpisode:
    s, a = data.states, data.applied
    flight = metrics.flight_mask(s.phase) & (s.t_s >= 0.0)
    q = s.q_world_body[flight]
    q_ref = attitude_reference_at(data.commands, s.tick[flight])
    keep = a.tick >= 0
    return WholeEpisode(
        t_s=s.t_s[flight],
        pos_world_m=s.pos_world_m[flight],
        vel_world_m_s=s.vel_world_m_s[flight],
        mass_kg=s.mass_kg[flight],
        attitude_error_deg=metrics.attitude_error_deg(q, q_ref) if q.shape[0] else np.zeros(0),
        applied_t_s=_episode_time(s, a.tick[keep], a.t_s[keep]),
        applied_upper_n=a.upper_n[keep],
        applied_lower_n=a.lower_n[keep],
    )


def _series(data: EpisodeData, f: _Flight, ref: _Reference, ticks: _Ticks) -> EpisodeSeries:
    a = data.applied
    return EpisodeSeries(
        t_s=f.t_s,
        pos_world_m=f.pos_world_m,
        vel_world_m_s=f.vel_world_m_s,
        mass_kg=f.mass_kg,
        pos_ref_m=ref.pos_m,
        vel_ref_m_s=ref.vel_m_s,
        mass_ref_kg=ref.mass_kg,
        pos_ref_kdtree_m=ref.pos_kdtree_m,
        t_mass_rate_s=f.t_mass_rate_s,
        mass_rate_kg_s=f.mass_rate_kg_s,
        mass_rate_ref_kg_s=ref.mass_rate_kg_s,
        attitude_error_deg=f.attitude_error_deg,
        attitude_distance=f.attitude_distance,
        applied_t_s=_episode_time(data.states, a.tick[ticks.keep], a.t_s[ticks.keep]),
        applied_upper_n=a.upper_n[ticks.keep],
        applied_lower_n=a.lower_n[ticks.keep],
        tick_ratio=metrics.tick_ratio(ticks.tick, ticks.command_tick),
        sched=ticks.named["T"],
        residual_q_n=ticks.named["|Q|"],
        command_age_ticks=ticks.command_age,
        path_pos_m=None if data.path is None else data.path.pos_world_m,
        t_f_measured_s=f.t_f_s,
        whole=_whole(data),
    )


def analyse_episode(data: EpisodeData, *, mcap: str = "") -> EpisodeAnalysis:
    """Everything of one episode, by the steps of the module docstring."""
    rep = EpisodeReport(
        episode=data.episode,
        mcap=mcap,
        n_states=len(data.states),
        n_commands=len(data.commands),
        n_applied=len(data.applied),
    )
    _read_verdict(rep, data.status)
    _read_plan(rep, data.path, data.path_after_release)
    flight = _flight_window(rep, data.states)
    _attitude_and_mass_rate(rep, flight, data.commands)
    ref = _tracking(rep, flight, data.path)
    _in_force(rep, data, flight)
    ticks = _on_sim_ticks(rep, data, flight, ref)
    _correlations(rep, ticks.named)
    _scheduling(rep, data, flight, ticks)
    series = _series(data, flight, ref, ticks)
    series.replan_t_s = np.asarray(rep.replan_t_s, dtype=float)
    return EpisodeAnalysis(rep, series)
