"""The end-of-run summary: the simulator's verdict per episode plus the figures of the recording,
printed and written as JSON (``run_all.py --summary-json``); and the run's own notes: the faults
injected and what they did, the nodes that stopped, the episodes not flown."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from lander_bringup.orchestrator import EpisodeEnd
    from lander_bringup.session import RunOutcome
    from lander_core.faults import Fault

#: In-flight re-planning: re-plans that took over, re-plans that failed or came late (the path
#: in force kept), the guidance's CPU per re-plan, the tracking against the path in force (the
#: headline RMSEs are against the first plan).
REPLAN_KEYS = (
    "replans", "replans_failed", "replan_cpu_mean_ms", "replan_cpu_max_ms",
    "rmse_position_m_in_force", "rmse_velocity_m_s_in_force",
)  # fmt: skip
#: Per-episode keys of the summary JSON, in this order.
SUMMARY_KEYS = (
    "episode", "outcome", "reason", "landed", "guidance_status", "guidance_reason",
    "touchdown_speed_m_s", "touchdown_vertical_speed_m_s", "touchdown_horizontal_speed_m_s",
    "touchdown_tilt_deg", "max_tilt_in_flight_deg", "miss_distance_m", "miss_horizontal_m",
    "fuel_used_kg", "fuel_planned_kg", "t_f_guidance_s", "t_f_measured_s", "rmse_position_m",
    "rmse_velocity_m_s", "rmse_attitude", "rmse_mass_kg", "rmse_mass_rate_kg_s",
    *("command_age_p50_ticks", "command_age_p95_ticks", "command_age_max_ticks"),
    *("command_age_p50_ms", "command_age_p95_ms", "command_age_max_ms"),
    "deadline_misses", "clock_deadline_misses", "stale_ticks", "effective_rate", "sim_lateness_s",
    "dropped_commands", "frozen_states", "faults", *REPLAN_KEYS, "mcap",
)  # fmt: skip
#: Figures of a flight, None in an episode that was not flown.
NOT_FLOWN_NONE = (
    "max_tilt_in_flight_deg", "rmse_position_m", "rmse_velocity_m_s", "rmse_attitude",
    "rmse_mass_kg", "rmse_mass_rate_kg_s", "t_f_measured_s",
)  # fmt: skip
#: Run-level keys of the summary JSON that :func:`run_notes` adds.
RUN_NOTE_KEYS = (
    "episodes_requested", "faults", "lost_nodes", "stopped_early", "shm_removed", "shm_kept",
    "logs",
)  # fmt: skip


def _clean(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def episode_summaries(ends: list[EpisodeEnd], record: Path) -> list[dict]:
    """One dict per episode with :data:`SUMMARY_KEYS` (and more), NaN as None."""
    from lander_analysis.report import analyse_recording
    from lander_core.types import Outcome

    try:
        reports = {r.episode: r.to_dict() for r in analyse_recording(record)}
        analysis_error = ""
    except Exception as exc:  # noqa: BLE001 - the verdicts still stand without the figures
        reports, analysis_error = {}, f"{type(exc).__name__}: {exc}"
    rows = []
    for end in ends:
        row = dict(reports.get(end.episode, {}))
        row.update(
            episode=end.episode,
            outcome=end.outcome.label,
            reason=end.reason,
            landed=end.landed,
            guidance_status=end.guidance_label,
            guidance_reason=end.guidance_message,
            dropped_commands=end.dropped_commands,
            frozen_states=end.frozen_states,
            faults=end.faults,
            judged_by=end.judged_by,
            touchdown_speed_m_s=end.touchdown_speed_m_s,
            touchdown_vertical_speed_m_s=end.touchdown_vertical_speed_m_s,
            touchdown_horizontal_speed_m_s=end.touchdown_horizontal_speed_m_s,
            touchdown_tilt_deg=end.touchdown_tilt_deg,
            max_tilt_in_flight_deg=end.max_tilt_in_flight_deg,
            miss_distance_m=end.miss_distance_m,
            miss_horizontal_m=end.miss_horizontal_m,
            fuel_used_kg=end.fuel_used_kg,
            stale_commands=end.stale_commands,
            rejected_commands=end.rejected_commands,
            oversize_commands=end.oversize_commands,
            clock_deadline_misses=end.clock_deadline_misses,
            wall_time_s=end.wall_time_s,
            mcap=str(record),
        )
        if analysis_error:
            row["analysis_error"] = analysis_error
        if end.outcome is Outcome.NOT_FLOWN:  # never released: no figure of a flight
            row.update(dict.fromkeys(NOT_FLOWN_NONE))
        for key in SUMMARY_KEYS:
            row.setdefault(key, None)
        rows.append({k: _clean(v) for k, v in row.items()})
    return rows


def _fmt(value, spec: str, unit: str = "") -> str:
    if value is None:
        return "n/a"
    return f"{value:{spec}}{unit}"


def scheduling_line(r: dict) -> str:
    """Command age, deadline misses, stale ticks and the clock's rate or lateness, in words."""
    ticks = "/".join(_fmt(r.get(f"command_age_{q}_ticks"), ".0f") for q in ("p50", "p95", "max"))
    ms = "/".join(_fmt(r.get(f"command_age_{q}_ms"), ".1f") for q in ("p50", "p95", "max"))
    misses = r.get("deadline_misses")
    line = (
        f"command age p50/p95/max {ticks} ticks ({ms} ms); "
        f"{'n/a' if misses is None else misses} deadline misses, {r.get('stale_ticks') or 0} "
        f"stale ticks; rate x{_fmt(r.get('effective_rate'), '.2f')}"
    )
    if r.get("sim_lateness_s") is not None:
        line += f", simulator {r['sim_lateness_s']:.2f} s behind the wall clock"
    return line


def print_summary(rows: list[dict], *, wall_s: float) -> None:
    print()
    for r in rows:
        print(f"episode {r['episode']}: {r['outcome'].upper()}  ({r['reason']})")
        if r.get("guidance_status"):
            said = f": {r['guidance_reason']}" if r.get("guidance_reason") else ""
            print(f"  guidance            {r['guidance_status']}{said}")
        print(
            f"  touchdown speed     {_fmt(r['touchdown_speed_m_s'], '.3f', ' m/s')} (vertical "
            f"{_fmt(r['touchdown_vertical_speed_m_s'], '.3f')}, horizontal "
            f"{_fmt(r['touchdown_horizontal_speed_m_s'], '.3f')}), tilt "
            f"{_fmt(r['touchdown_tilt_deg'], '.2f', ' deg')}"
        )
        print(f"  largest tilt        {_fmt(r['max_tilt_in_flight_deg'], '.1f', ' deg')} in flight")
        print(
            f"  miss distance       {_fmt(r['miss_distance_m'], '.3f', ' m')} "
            f"({_fmt(r.get('miss_horizontal_m'), '.3f', ' m')} horizontally)"
        )
        print(
            f"  propellant used     {_fmt(r['fuel_used_kg'], '.1f', ' kg')}   planned "
            f"{_fmt(r['fuel_planned_kg'], '.1f', ' kg')}"
        )
        print(
            f"  time of flight      {_fmt(r['t_f_measured_s'], '.2f', ' s')} measured, "
            f"{_fmt(r['t_f_guidance_s'], '.2f', ' s')} guidance"
        )
        print(
            f"  RMSE vs guidance    position {_fmt(r['rmse_position_m'], '.3f', ' m')}, "
            f"velocity {_fmt(r['rmse_velocity_m_s'], '.3f', ' m/s')}, "
            f"attitude {_fmt(r['rmse_attitude'], '.4f')}, "
            f"mass {_fmt(r['rmse_mass_kg'], '.1f', ' kg')}, "
            f"mass rate {_fmt(r['rmse_mass_rate_kg_s'], '.2f', ' kg/s')}"
        )
        if r.get("replans") or r.get("replans_failed"):
            print(
                f"  re-planning         {r['replans']} re-plans took over, "
                f"{r.get('replans_failed') or 0} failed or late; guidance CPU per re-plan "
                f"{_fmt(r.get('replan_cpu_mean_ms'), '.1f')} ms mean, "
                f"{_fmt(r.get('replan_cpu_max_ms'), '.1f')} ms max; RMSE vs path in force "
                f"position {_fmt(r.get('rmse_position_m_in_force'), '.3f', ' m')}, velocity "
                f"{_fmt(r.get('rmse_velocity_m_s_in_force'), '.3f', ' m/s')} (above: vs the "
                "first plan)"
            )
        print(f"  scheduling          {scheduling_line(r)}")
        if r.get("clock_deadline_misses"):
            print(
                f"  WARNING             the clock moved on {r['clock_deadline_misses']} times at "
                "its wall-clock deadline: the machine did not keep up, so this episode is not the "
                "experiment realtime would be"
            )
        if r.get("stale_commands") or r.get("rejected_commands") or r.get("oversize_commands"):
            print(
                f"  commands            {r['stale_commands']} stale ticks, "
                f"{r['rejected_commands']} rejected, {r.get('oversize_commands', 0)} oversize"
            )
        if r.get("faults"):
            print(
                f"  faults              {r['faults']}: {r.get('dropped_commands') or 0} commands "
                f"dropped, {r.get('frozen_states') or 0} states frozen"
            )
        if r.get("analysis_error"):
            print(f"  analysis failed: {r['analysis_error']}")
    landed = sum(1 for r in rows if r["landed"])
    if not rows:
        print("no episode flown")
        return
    record = f"; recording {rows[0]['mcap']}" if rows[0].get("mcap") else ""
    print(f"\n{landed}/{len(rows)} episodes landed; {wall_s:.1f} s wall{record}")


def fault_effect(fault: Fault, rows: list[dict], run: RunOutcome) -> str:
    """What a fault did, in words, from the run's record and the episodes' summaries."""
    from lander_core.faults import FaultKind

    if fault.kind is FaultKind.KILL:
        kill = next((k for k in run.kills if k.fault == fault), None)
        if kill is None or not kill.done:
            return f"not carried out: {kill.note if kill else 'no episode flown'}"
        text = f"{fault.node} killed at t = {kill.t_s:.2f} s of episode {kill.episode}"
        row = next((r for r in rows if r["episode"] == kill.episode), None)
        if row is not None:
            text += f"; episode {kill.episode} {row['outcome']} ({row['reason']})"
        if run.stopped_early:
            text += f"; {run.stopped_early}"
        return text
    flown = [r for r in rows if r.get("faults")]
    if not flown:
        return "no episode flown with it"
    if fault.kind is FaultKind.DROP_COMMANDS:
        dropped = sum(r.get("dropped_commands") or 0 for r in flown)
        total = sum(r.get("n_commands") or 0 for r in flown)
        share = f" ({dropped / total:.1%})" if total else ""
        return (
            f"{dropped} of {total} commands recorded dropped{share}, over {len(flown)} episode(s)"
        )
    if fault.kind is FaultKind.FREEZE_STATE:
        frozen = sum(r.get("frozen_states") or 0 for r in flown)
        return f"{frozen} states published frozen, over {len(flown)} episode(s)"
    ages = [
        "/".join(_fmt(r.get(f"command_age_{q}_ticks"), ".0f") for q in ("p50", "max"))
        for r in flown
    ]
    return "command age p50/max " + ", ".join(ages) + " ticks (per episode)"


def run_notes(
    run: RunOutcome, faults: tuple[Fault, ...], rows: list[dict], *, episodes: int, log_dir: Path
) -> dict:
    """The run-level keys of :data:`RUN_NOTE_KEYS`: what the run did besides its episodes."""
    return {
        "episodes_requested": episodes,
        "faults": [
            {"spec": f.spec, "kind": f.kind.value, "effect": fault_effect(f, rows, run)}
            for f in faults
        ],
        "lost_nodes": [n.to_dict() for n in run.lost],
        "stopped_early": run.stopped_early or None,
        "shm_removed": sorted(run.shm_removed),
        "shm_kept": {name: sorted(pids) for name, pids in sorted(run.shm_kept.items())},
        "logs": str(log_dir),
    }


def print_run_notes(notes: dict) -> None:
    """The faults, the lost nodes and the episodes not flown (nothing when there are none)."""
    for f in notes["faults"]:
        print(f"fault {f['spec']}: {f['effect']}")
    for n in notes["lost_nodes"]:
        by = f" by --fault {n['fault']}" if n["fault"] else ""
        at = f" at t = {n['t_s']:.2f} s" if n["t_s"] is not None else ""
        where = f" in episode {n['episode']}{at}" if n["episode"] else " before any episode"
        print(f"node lost: {n['node']} ({n['role']}) {n['cause']}{by}{where}")
    if notes["lost_nodes"]:
        print(f"  logs in {notes['logs']}")
    if notes["stopped_early"]:
        print(f"run stopped early: {notes['stopped_early']}")
    if notes["shm_removed"]:
        print(f"shared memory left by stopped nodes, removed: {len(notes['shm_removed'])} entries")


def write_summary_json(
    path: Path,
    rows: list[dict],
    *,
    scenario: str,
    profile: str,
    mode: str,
    time_factor: float,
    wall_time_s: float,
    gnc: str,
    settings: dict | None = None,
) -> None:
    """The run's summary as JSON: the run's settings, then one object per episode (``rows``).

    ``time_factor`` is the simulation time per wall time asked for (``--rate`` in mode fast, 1
    otherwise); the file names it ``rate``, like the option (each episode's ``effective_rate`` is
    what it got). ``settings``: more run-level keys (time of flight, injected latency, clock).
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(
        json.dumps(
            {
                "scenario": scenario,
                "profile": profile,
                "gnc": gnc,
                "mode": mode,
                "rate": time_factor,
                "wall_time_s": wall_time_s,
                **(settings or {}),
                "episodes": rows,
            },
            indent=2,
            allow_nan=False,
            default=str,
        )
    )
