"""The end-of-run summary: the simulator's verdict per episode plus the figures of the recording,
printed and written as JSON (``run_all.py --summary-json``)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from lander_bringup.orchestrator import EpisodeEnd

#: In-flight re-planning: re-plans that took over, re-plans that failed or came late (the path
#: in force kept), the guidance's CPU per re-plan, the tracking against the path in force (the
#: headline RMSEs are against the first plan).
REPLAN_KEYS = (
    "replans", "replans_failed", "replan_cpu_mean_ms", "replan_cpu_max_ms",
    "rmse_position_m_in_force", "rmse_velocity_m_s_in_force",
)  # fmt: skip
#: Per-episode keys of the summary JSON, in this order.
SUMMARY_KEYS = (
    "episode", "outcome", "reason", "landed", "touchdown_speed_m_s",
    "touchdown_vertical_speed_m_s", "touchdown_horizontal_speed_m_s", "touchdown_tilt_deg",
    "max_tilt_in_flight_deg", "miss_distance_m",
    "fuel_used_kg", "fuel_planned_kg", "t_f_guidance_s", "t_f_measured_s", "rmse_position_m",
    "rmse_velocity_m_s", "rmse_attitude", "rmse_mass_kg", "rmse_mass_rate_kg_s",
    *("command_age_p50_ticks", "command_age_p95_ticks", "command_age_max_ticks"),
    *("command_age_p50_ms", "command_age_p95_ms", "command_age_max_ms"),
    "deadline_misses", "clock_deadline_misses", "stale_ticks", "effective_rate", "sim_lateness_s",
    *REPLAN_KEYS,
    "mcap",
)  # fmt: skip


def _clean(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def episode_summaries(ends: list[EpisodeEnd], record: Path) -> list[dict]:
    """One dict per episode with :data:`SUMMARY_KEYS` (and more), NaN as None."""
    from lander_analysis.report import analyse_recording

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
            outcome=end.outcome.name.lower(),
            reason=end.reason,
            landed=end.landed,
            touchdown_speed_m_s=end.touchdown_speed_m_s,
            touchdown_vertical_speed_m_s=end.touchdown_vertical_speed_m_s,
            touchdown_horizontal_speed_m_s=end.touchdown_horizontal_speed_m_s,
            touchdown_tilt_deg=end.touchdown_tilt_deg,
            max_tilt_in_flight_deg=end.max_tilt_in_flight_deg,
            miss_distance_m=end.miss_distance_m,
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
        print(
            f"  touchdown speed     {_fmt(r['touchdown_speed_m_s'], '.3f', ' m/s')} (vertical "
            f"{_fmt(r['touchdown_vertical_speed_m_s'], '.3f')}, horizontal "
            f"{_fmt(r['touchdown_horizontal_speed_m_s'], '.3f')}), tilt "
            f"{_fmt(r['touchdown_tilt_deg'], '.2f', ' deg')}"
        )
        print(f"  largest tilt        {_fmt(r['max_tilt_in_flight_deg'], '.1f', ' deg')} in flight")
        print(f"  miss distance       {_fmt(r['miss_distance_m'], '.3f', ' m')}")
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
        if r.get("analysis_error"):
            print(f"  analysis failed: {r['analysis_error']}")
    landed = sum(1 for r in rows if r["landed"])
    if not rows:
        print("no episode flown")
        return
    record = f"; recording {rows[0]['mcap']}" if rows[0].get("mcap") else ""
    print(f"\n{landed}/{len(rows)} episodes landed; {wall_s:.1f} s wall{record}")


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
