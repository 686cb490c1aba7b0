"""The envelope campaign's report: outcome classes, confidence intervals, distributions, figures.

Every draw falls in exactly one class, decided in this order:

1. ``not flown``: the job ended in ``error`` (the engine could not fly it) or ``lost`` (its
   worker died more often than the retries allow); its reason is listed;
2. ``not plannable``: the guidance found no pinpoint landing (status ``min_landing_error``,
   ``infeasible``, ``invalid_request``, ``error``, or, on the graph engine, no path published).
   The release point is outside what the guidance can land from: a finding about the envelope,
   not a crash of the controller, whatever the vehicle then did. Counted by status; the offline
   engine does not fly a draw without a path, the graph flies it with the thrusters off;
3. ``landed soft``: plannable, landed (all four feet down, at rest, upright), touchdown at most
   :data:`SOFT_TOUCHDOWN_M_S`;
4. ``landed hard``: plannable, landed, touchdown faster than that;
5. ``failed``: plannable and not landed; the outcome and the simulator's reason are listed.

Fractions are of the plannable draws, each with its Wilson score interval at 95 %.
"""

from __future__ import annotations

import csv
import math
import textwrap
from pathlib import Path
from typing import Any

import numpy as np

#: The touchdown speed a landing must not exceed to count as soft, m/s.
SOFT_TOUCHDOWN_M_S = 0.5
#: z of the two-sided 95 % normal quantile, for the Wilson interval.
Z_95 = 1.959963984540054

NOT_FLOWN, NOT_PLANNABLE, SOFT, HARD, FAILED = (
    "not flown", "not plannable", "landed soft", "landed hard", "failed",
)  # fmt: skip
CLASSES = (SOFT, HARD, FAILED, NOT_PLANNABLE, NOT_FLOWN)
#: Colour of each class in the figures.
COLOURS = {SOFT: "tab:green", HARD: "tab:olive", FAILED: "tab:red", NOT_PLANNABLE: "tab:gray",
           NOT_FLOWN: "black"}  # fmt: skip


def wilson_interval(successes: int, trials: int, z: float = Z_95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (``(nan, nan)`` for no trials)."""
    if trials <= 0:
        return math.nan, math.nan
    if not 0 <= successes <= trials:
        raise ValueError(f"successes must be in [0, {trials}], got {successes}")
    p = successes / trials
    z2n = z * z / trials
    centre = (p + z2n / 2.0) / (1.0 + z2n)
    half = z * math.sqrt(p * (1.0 - p) / trials + z2n / (4.0 * trials)) / (1.0 + z2n)
    return max(0.0, centre - half), min(1.0, centre + half)


def classify(result: dict[str, Any]) -> tuple[str, dict[str, Any]]:
    """The class of one draw's result and its episode row (empty when not flown)."""
    if result.get("status") != "done" or not result.get("episodes"):
        return NOT_FLOWN, {}
    row = result["episodes"][0]
    if row.get("guidance_status") != "optimal":
        return NOT_PLANNABLE, row
    if not row.get("landed"):
        return FAILED, row
    speed = row.get("touchdown_speed_m_s")
    if speed is not None and speed <= SOFT_TOUCHDOWN_M_S:
        return SOFT, row
    return HARD, row


def draw_rows(jobs, results: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    """One flat row per draw: what was drawn, the GNC that flew it, its class and its figures."""
    rows = []
    for job in jobs:
        result = results.get(job.id, {"status": "missing", "reason": "no result"})
        cls, ep = classify(result)
        d = job.meta["draw"]
        fuel_used, fuel_planned = ep.get("fuel_used_kg"), ep.get("fuel_planned_kg")
        ratio = (
            fuel_used / fuel_planned
            if fuel_used is not None and fuel_planned not in (None, 0.0)
            else None
        )
        rows.append({
            "draw": job.id,
            "index": d["index"],
            "gnc": job.gnc,
            "class": cls,
            "x_m": d["release_pos_m"][0],
            "y_m": d["release_pos_m"][1],
            "z_m": d["release_pos_m"][2],
            "vx_m_s": d["release_vel_m_s"][0],
            "vy_m_s": d["release_vel_m_s"][1],
            "vz_m_s": d["release_vel_m_s"][2],
            "divert_m": d["divert_m"],
            "wind": d["wind"],
            "dry_mass_scale": d["dry_mass_scale"],
            "thrust_scale": d["thrust_scale"],
            "latency": d["latency"],
            "job_status": result.get("status"),
            "guidance_status": ep.get("guidance_status"),
            "outcome": ep.get("outcome"),
            "reason": ep.get("reason") if ep else result.get("reason", ""),
            "guidance_reason": ep.get("guidance_reason", ""),
            "touchdown_speed_m_s": ep.get("touchdown_speed_m_s"),
            "touchdown_vertical_speed_m_s": ep.get("touchdown_vertical_speed_m_s"),
            "touchdown_horizontal_speed_m_s": ep.get("touchdown_horizontal_speed_m_s"),
            "touchdown_tilt_deg": ep.get("touchdown_tilt_deg"),
            "miss_distance_m": ep.get("miss_distance_m"),
            "fuel_used_kg": fuel_used,
            "fuel_planned_kg": fuel_planned,
            "fuel_ratio": ratio,
            "attempts": result.get("attempts"),
        })  # fmt: skip
    return rows


def _percentiles(values: list[float]) -> dict[str, float]:
    vals = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if vals.size == 0:
        return {"n": 0}
    p5, p50, p95 = np.percentile(vals, [5, 50, 95])
    return {"n": int(vals.size), "min": float(vals.min()), "p5": float(p5), "p50": float(p50),
            "p95": float(p95), "max": float(vals.max()), "mean": float(vals.mean())}  # fmt: skip


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Counts, fractions with their intervals, statuses and distributions (JSON-ready)."""
    counts = {c: sum(1 for r in rows if r["class"] == c) for c in CLASSES}
    plannable = counts[SOFT] + counts[HARD] + counts[FAILED]
    landed = counts[SOFT] + counts[HARD]
    statuses: dict[str, int] = {}
    for r in rows:
        if r["class"] != NOT_FLOWN:
            key = r["guidance_status"] or "none"
            statuses[key] = statuses.get(key, 0) + 1
    flown_plannable = [r for r in rows if r["class"] in (SOFT, HARD, FAILED)]
    landed_rows = [r for r in rows if r["class"] in (SOFT, HARD)]
    return {
        "draws": len(rows),
        "counts": counts,
        "plannable": plannable,
        "landed": landed,
        "landed_fraction": landed / plannable if plannable else None,
        "landed_interval_95": wilson_interval(landed, plannable),
        "soft_fraction": counts[SOFT] / plannable if plannable else None,
        "soft_interval_95": wilson_interval(counts[SOFT], plannable),
        "guidance_statuses": dict(sorted(statuses.items())),
        "touchdown_speed_m_s": _percentiles([r["touchdown_speed_m_s"] for r in flown_plannable]),
        "miss_distance_m_landed": _percentiles([r["miss_distance_m"] for r in landed_rows]),
        "fuel_ratio": _percentiles([r["fuel_ratio"] for r in flown_plannable]),
        "retried": sum(1 for r in rows if (r["attempts"] or 1) > 1),
    }


def _fmt(value, spec: str = ".3f") -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "n/a"
    return format(value, spec)


def _interval(pair) -> str:
    lo, hi = pair
    return "n/a" if not math.isfinite(lo) else f"[{lo:.3f}, {hi:.3f}]"


def markdown(rows: list[dict[str, Any]], summary: dict[str, Any], header: str) -> str:
    c = summary["counts"]
    lines = [
        header,
        "",
        f"{summary['draws']} draws: {c[SOFT]} landed soft (touchdown <= {SOFT_TOUCHDOWN_M_S:g} "
        f"m/s), {c[HARD]} landed hard, {c[FAILED]} failed, {c[NOT_PLANNABLE]} not plannable, "
        f"{c[NOT_FLOWN]} not flown"
        + (f"; {summary['retried']} retried after a lost worker" if summary["retried"] else "")
        + ".",
        "",
        "| of the plannable draws | fraction | 95 % interval (Wilson) |",
        "|---|---|---|",
        f"| landed ({summary['landed']}/{summary['plannable']}) | "
        f"{_fmt(summary['landed_fraction'])} | {_interval(summary['landed_interval_95'])} |",
        f"| landed, touchdown <= {SOFT_TOUCHDOWN_M_S:g} m/s ({c[SOFT]}/{summary['plannable']}) | "
        f"{_fmt(summary['soft_fraction'])} | {_interval(summary['soft_interval_95'])} |",
        "",
        "Guidance statuses: "
        + ", ".join(f"{k} {v}" for k, v in summary["guidance_statuses"].items()),
        "",
        "| distribution | n | min | p5 | median | p95 | max |",
        "|---|---|---|---|---|---|---|",
    ]
    for title, key in (
        ("touchdown speed, plannable draws (m/s)", "touchdown_speed_m_s"),
        ("miss distance, landed (m)", "miss_distance_m_landed"),
        ("propellant used / planned, plannable draws", "fuel_ratio"),
    ):
        d = summary[key]
        if d["n"] == 0:
            lines.append(f"| {title} | 0 | | | | | |")
            continue
        lines.append(
            f"| {title} | {d['n']} | {d['min']:.3f} | {d['p5']:.3f} | {d['p50']:.3f} | "
            f"{d['p95']:.3f} | {d['max']:.3f} |"
        )
    listed = [r for r in rows if r["class"] in (FAILED, NOT_PLANNABLE, NOT_FLOWN)]
    lines += ["", f"Every draw that did not land ({len(listed)}):", ""]
    if listed:
        lines += [
            "| draw | class | release (m) | velocity (m/s) | wind | plant (m, T) | guidance | "
            "outcome | reason | touchdown (m/s) |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for r in listed:
            reason = r["reason"] if r["class"] != NOT_PLANNABLE else r["guidance_reason"]
            lines.append(
                f"| {r['draw']} | {r['class']} | ({r['x_m']:.1f}, {r['y_m']:.1f}, {r['z_m']:.1f})"
                f" | ({r['vx_m_s']:.1f}, {r['vy_m_s']:.1f}, {r['vz_m_s']:.1f}) | {r['wind']} | "
                f"{r['dry_mass_scale']:.3f}, {r['thrust_scale']:.3f} | "
                f"{r['guidance_status'] or 'n/a'} | {r['outcome'] or 'n/a'} | "
                f"{(reason or '').replace('|', '/')} | {_fmt(r['touchdown_speed_m_s'])} |"
            )
    return "\n".join(lines) + "\n"


def write_csv(rows: list[dict[str, Any]], path: Path) -> None:
    with Path(path).open("w", newline="") as stream:
        writer = csv.DictWriter(stream, fieldnames=list(rows[0]) if rows else ["draw"])
        writer.writeheader()
        writer.writerows(rows)


def _wrapped(title: str, width: int) -> str:
    """A figure title in lines of at most ``width`` characters (a campaign's header is long)."""
    return "\n".join(textwrap.wrap(title, width))


def figures(rows: list[dict[str, Any]], target_m, out: Path, title: str) -> list[Path]:
    """The map of release points by class and the histograms; returns the files written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    target = np.asarray(target_m, dtype=float)
    fig, (top, side) = plt.subplots(1, 2, figsize=(12.5, 5.6))
    for cls in CLASSES:
        sel = [r for r in rows if r["class"] == cls]
        if not sel:
            continue
        label = f"{cls} ({len(sel)})"
        x = [r["x_m"] - target[0] for r in sel]
        y = [r["y_m"] - target[1] for r in sel]
        top.scatter(x, y, s=18, c=COLOURS[cls], label=label, edgecolors="none", alpha=0.85)
        side.scatter([r["divert_m"] for r in sel], [r["z_m"] for r in sel], s=18,
                     c=COLOURS[cls], label=label, edgecolors="none", alpha=0.85)  # fmt: skip
    top.scatter([0.0], [0.0], marker="x", c="black", s=60, label="target")
    top.set_aspect("equal")
    top.set_xlabel("release x - target x (m)")
    top.set_ylabel("release y - target y (m)")
    top.set_title("release points, seen from above")
    side.set_xlabel("horizontal divert (m)")
    side.set_ylabel("release height z (m)")
    side.set_title("release points: divert and height")
    top.legend(loc="upper left", fontsize=8, framealpha=0.8)
    fig.suptitle(_wrapped(title, 130), fontsize=9)
    fig.tight_layout()
    map_path = out / "envelope_map.png"
    fig.savefig(map_path, dpi=110)
    plt.close(fig)

    plannable = [r for r in rows if r["class"] in (SOFT, HARD, FAILED)]
    landed = [r for r in rows if r["class"] in (SOFT, HARD)]
    panels = (
        ("touchdown speed (m/s)", [r["touchdown_speed_m_s"] for r in plannable],
         "plannable draws", SOFT_TOUCHDOWN_M_S),
        ("miss distance (m)", [r["miss_distance_m"] for r in landed], "landed draws", None),
        ("propellant used / planned", [r["fuel_ratio"] for r in plannable], "plannable draws",
         1.0),
    )  # fmt: skip
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    for ax, (xlabel, values, who, line) in zip(axes, panels, strict=True):
        vals = [v for v in values if v is not None and math.isfinite(v)]
        if vals:
            ax.hist(vals, bins=min(30, max(5, len(vals) // 3)), color="tab:blue", alpha=0.8)
        if line is not None:
            ax.axvline(line, color="tab:red", linestyle="--", linewidth=1)
        ax.set_xlabel(xlabel)
        ax.set_ylabel("draws")
        ax.set_title(f"{xlabel}: {len(vals)} {who}", fontsize=9)
    fig.suptitle(_wrapped(title, 150), fontsize=9)
    fig.tight_layout()
    hist_path = out / "envelope_histograms.png"
    fig.savefig(hist_path, dpi=110)
    plt.close(fig)
    return [map_path, hist_path]
