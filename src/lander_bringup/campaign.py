"""``python bringup/campaign.py --preset table2``: the paper's campaign, 6 input sets x N episodes.

Each input set runs as one ``run_all.py`` job (its nodes reused across the set's episodes) on a
domain of its own; ``--jobs`` runs several at once. The result folder holds one recording per
input set, the per-episode figures, ``table2.md`` / ``table2.csv`` laid out like the paper's
Table 2 with the paper's numbers beside ours and the scheduling each set got (command age,
deadline misses, rate), a summary figure and ``campaign.json``.

The input sets fly the paper's times of flight (13 s and 14 s, their ``paper.t_f_guidance_s``);
``--tof searched`` flies the fuel-optimal one the guidance finds instead. ``--latency`` injects a
command age in lockstep or fast mode (``from:DIR``: each set the ages of its own recording in the
campaign folder DIR, e.g. a realtime campaign).

    python bringup/campaign.py --compare RUN_DIR_A RUN_DIR_B [...]

sets campaigns side by side (landed, RMSE, command age), the realtime one as the reference
column, and writes ``compare.md`` into the first folder.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import re
import subprocess
import sys
import textwrap
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from datetime import datetime
from pathlib import Path

from lander_analysis.timing import figures_of_histogram, merge_histograms
from lander_bringup.cli import HelpFormatter, campaign_failures, description
from lander_bringup.run import add_timing_options, resolve_latency
from lander_control.config import AllocationMethod, ReferenceMode
from lander_control.gnc import DEFAULT_GNC, load_gnc
from lander_core import files
from lander_core.profile import DEFAULT_PROFILE, load_profile
from lander_core.scenario import load_scenario
from lander_core.types import RunMode
from lander_core.validate import ConfigError
from lander_msgs_py import rosenv

ROOT = Path(__file__).resolve().parents[2]
PRESETS = {"table2": [f"table2-{i}" for i in range(1, 7)]}

#: (column title, our key, the paper's key, format) of the table, in the paper's order.
COLUMNS = (
    ("t_f guidance (s)", "t_f_guidance_s", "t_f_guidance_s", ".2f"),
    ("t_f measured (s)", "t_f_measured_s", "t_f_measured_s", ".2f"),
    ("RMSE r (m)", "rmse_position_m", "rmse_position_m", ".2f"),
    ("RMSE v (m/s)", "rmse_velocity_m_s", "rmse_velocity_m_s", ".2f"),
    ("RMSE q", "rmse_attitude", "rmse_attitude", ".3f"),
    ("RMSE m (kg)", "rmse_mass_kg", "rmse_mass_kg", ".2f"),
    ("RMSE m_dot (kg/s)", "rmse_mass_rate_kg_s", "rmse_mass_rate_kg_s", ".2f"),
    ("Pr(T, q err)", "pr_sched_attitude", "pr_sched_attitude", ".2f"),
    ("Pr(T, m_dot ratio)", "pr_sched_mass_rate", "pr_sched_mass_rate", ".2f"),
    ("Pr(abs Q, q err)", "pr_q_attitude", "pr_q_attitude", ".2f"),
    ("Pr(abs Q, m_dot ratio)", "pr_q_mass_rate", "pr_q_mass_rate", ".2f"),
    ("Pr(abs Q, T)", "pr_q_sched", "pr_q_sched", ".2f"),
)
#: Extra figures of ours (the paper has no column for them), against the KD-tree reference too.
EXTRA = (
    "rmse_position_m_kdtree",
    "rmse_velocity_m_s_kdtree",
    "rmse_attitude_kdtree",
    "rmse_mass_kg_kdtree",
    "rmse_mass_rate_kg_s_kdtree",
    "fuel_used_kg",
    "fuel_planned_kg",
    "touchdown_speed_m_s",
    "miss_distance_m",
    "touchdown_vertical_speed_m_s",
    "touchdown_horizontal_speed_m_s",
    "touchdown_tilt_deg",
    "max_tilt_in_flight_deg",
    "replans",
    "replans_failed",
    "replan_cpu_mean_ms",
    "rmse_position_m_in_force",
    "rmse_velocity_m_s_in_force",
)
#: Worst episode of a set (the landing targets hold for every episode): row key ``KEY_max``.
WORST = ("miss_distance_m", "touchdown_speed_m_s", "replan_cpu_max_ms")
#: Scheduling figures summed over a set's episodes (means: ``TIMING_MEANS``).
TIMING_SUMS = ("deadline_misses", "clock_deadline_misses", "stale_ticks")
TIMING_MEANS = ("effective_rate", "sim_lateness_s")
#: What a comparison of campaigns sets side by side: (title, row key, format).
COMPARED = (
    ("RMSE r (m)", "rmse_position_m", ".2f"),
    ("RMSE v (m/s)", "rmse_velocity_m_s", ".2f"),
    ("RMSE q", "rmse_attitude", ".3f"),
    ("RMSE m (kg)", "rmse_mass_kg", ".1f"),
    ("t_f measured (s)", "t_f_measured_s", ".2f"),
)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="campaign.py",
        description=description(__doc__),
        formatter_class=HelpFormatter,
    )
    p.add_argument(
        "--compare",
        nargs="+",
        type=Path,
        metavar="RUN_DIR",
        default=None,
        help="set finished campaigns side by side (the realtime one as the reference) instead "
        "of running one",
    )
    p.add_argument("--preset", choices=sorted(PRESETS), default="table2")
    p.add_argument("--episodes", type=int, default=20, help="episodes per input set")
    p.add_argument("--mode", choices=RunMode.names(), default=RunMode.FAST.value)
    p.add_argument(
        "--rate",
        type=float,
        default=files.node_parameters("sim")["time_factor"],
        help="time factor of --mode fast",
    )
    p.add_argument("--jobs", type=int, default=1, help="input sets run at once")
    add_timing_options(p)
    p.add_argument(
        "--free-clock", action="store_true", help="fast mode: /clock runs free of the controller"
    )
    p.add_argument("--profile", default=None, help="vehicle profile for every input set")
    p.add_argument(
        "--gnc", default=DEFAULT_GNC, help="GNC selection: paper, improved or a YAML file"
    )
    p.add_argument("--allocation", default=None, choices=[m.value for m in AllocationMethod])
    p.add_argument("--reference", default=None, choices=[m.value for m in ReferenceMode])
    p.add_argument(
        "--sets",
        default=None,
        help="comma-separated subset of the preset's input sets, e.g. table2-1,table2-6",
    )
    p.add_argument("--out", type=Path, default=None, help="result folder (default: runs/...)")
    p.add_argument("--no-figures", action="store_true", help="skip the per-episode figures")
    p.add_argument(
        "--bridge",
        action="store_true",
        help="also start the standard-message bridge in every set's run (left out by default: "
        "a campaign measures timing, and the bridge is one more process taking CPU)",
    )
    return p


class Progress:
    """One progress bar over all episodes of all jobs (thread-safe)."""

    def __init__(self, total: int) -> None:
        self.total, self.done, self.landed = total, 0, 0
        self._lock = threading.Lock()
        self._start = time.monotonic()
        self._tty = sys.stderr.isatty()

    def episode(self, landed: bool) -> None:
        with self._lock:
            self.done += 1
            self.landed += int(landed)
            width = 30
            filled = int(width * self.done / self.total)
            line = (
                f"[{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} episodes, "
                f"{self.landed} landed, {time.monotonic() - self._start:.0f} s"
            )
            sys.stderr.write(("\r" + line) if self._tty else (line + "\n"))
            if self._tty and self.done == self.total:
                sys.stderr.write("\n")
            sys.stderr.flush()


_EPISODE_LINE = re.compile(r"^run_all: episode \d+: (\w+)")


def run_set(name: str, args, out: Path, domain_id: int, progress: Progress) -> dict:
    summary = out / f"{name}.json"
    argv = [
        sys.executable,
        str(ROOT / "bringup" / "run_all.py"),
        "--scenario",
        name,
        "--episodes",
        str(args.episodes),
        "--mode",
        args.mode,
        "--rate",
        str(args.rate),
        "--record",
        str(out / f"{name}.mcap"),
        "--summary-json",
        str(summary),
        "--domain-id",
        str(domain_id),
        "--quiet",
    ]
    for flag in ("profile", "gnc", "allocation", "reference", "latency"):
        if getattr(args, flag):
            argv += [f"--{flag}", getattr(args, flag)]
    if not getattr(args, "bridge", False):
        argv.append("--no-bridge")
    argv += ["--tof", args.tof, "--latency-seed", str(args.latency_seed)]
    if args.replan_hz is not None:
        argv += ["--replan-hz", str(args.replan_hz)]
    if args.free_clock:
        argv.append("--free-clock")
    env = rosenv.child_env(domain_id=domain_id, log_dir=out / "logs" / name / "ros")
    log = (out / "logs" / f"{name}.out").open("w")
    proc = subprocess.Popen(
        argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    for line in proc.stdout:
        log.write(line)
        match = _EPISODE_LINE.match(line)
        if match:
            progress.episode(match.group(1) == "landed")
    code = proc.wait()
    log.close()
    result = {"name": name, "exit_code": code, "episodes": []}
    if summary.is_file():
        result.update(json.loads(summary.read_text()))
    return result


def _mean(values) -> float:
    vals = [v for v in values if v is not None and math.isfinite(v)]
    return sum(vals) / len(vals) if vals else math.nan


def aggregate(results: list[dict]) -> list[dict]:
    rows = []
    for res in results:
        scenario = load_scenario(res["name"])
        eps = res.get("episodes", [])
        row = {
            "input_set": res["name"],
            "wind": scenario.wind.name,
            "r_0": tuple(float(x) for x in scenario.initial_pos_m),
            "episodes": len(eps),
            "landed": sum(1 for e in eps if e.get("landed")),
            "exit_code": res["exit_code"],
        }
        for _title, key, _paper_key, _fmt in COLUMNS:
            row[key] = _mean(e.get(key) for e in eps)
        for key in EXTRA + TIMING_MEANS:
            row[key] = _mean(e.get(key) for e in eps)
        for key in WORST:
            known = [e[key] for e in eps if e.get(key) is not None and math.isfinite(e[key])]
            row[f"{key}_max"] = max(known) if known else math.nan
        for key in TIMING_SUMS:
            known = [e.get(key) for e in eps if e.get(key) is not None]
            row[key] = sum(known) if known else None
        row["command_age_histogram"] = merge_histograms(e.get("command_age_histogram") for e in eps)
        row["paper"] = scenario.paper.as_dict()
        rows.append(row)
    return rows


def _cell(value, fmt: str) -> str:
    return "n/a" if value is None or not math.isfinite(value) else format(value, fmt)


def write_tables(rows: list[dict], out: Path, header: str) -> None:
    titles = ["input set", "wind", "r_0", "landed"] + [t for t, *_ in COLUMNS]
    lines = [
        header,
        "",
        "Each cell: ours / paper (mean over the input set's episodes; RMSE "
        "against the time-indexed reference).",
        "",
        "| " + " | ".join(titles) + " |",
        "|" + "---|" * len(titles),
    ]
    for r in rows:
        r0 = "(" + ", ".join(f"{x:g}" for x in r["r_0"]) + ")"
        cells = [r["input_set"], r["wind"], r0, f"{r['landed']}/{r['episodes']}"]
        cells += [
            f"{_cell(r[key], fmt)} / {_cell(r['paper'].get(pk), fmt)}"
            for _t, key, pk, fmt in COLUMNS
        ]
        lines.append("| " + " | ".join(cells) + " |")
    lines += [
        "",
        "Against the KD-tree reference (the paper's way), ours only:",
        "",
        "| input set | RMSE r (m) | RMSE v (m/s) | RMSE q | RMSE m (kg) | RMSE m_dot (kg/s) "
        "| fuel used / planned (kg) | touchdown speed (m/s) | miss (m) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    touchdown = [
        "",
        "Touchdown (mean over the input set's episodes):",
        "",
        "| input set | landed | speed (m/s) | vertical (m/s) | horizontal (m/s) | tilt (deg) "
        "| largest tilt in flight (deg) | fuel used / planned |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        ratio = (
            r["fuel_used_kg"] / r["fuel_planned_kg"]
            if math.isfinite(r["fuel_used_kg"]) and r["fuel_planned_kg"]
            else math.nan
        )
        touchdown.append(
            f"| {r['input_set']} | {r['landed']}/{r['episodes']} | "
            f"{_cell(r['touchdown_speed_m_s'], '.3f')} | "
            f"{_cell(r['touchdown_vertical_speed_m_s'], '.3f')} | "
            f"{_cell(r['touchdown_horizontal_speed_m_s'], '.3f')} | "
            f"{_cell(r['touchdown_tilt_deg'], '.2f')} | {_cell(r['max_tilt_in_flight_deg'], '.1f')}"
            f" | {_cell(ratio, '.3f')} |"
        )
    for r in rows:
        lines.append(
            f"| {r['input_set']} | {_cell(r['rmse_position_m_kdtree'], '.2f')} | "
            f"{_cell(r['rmse_velocity_m_s_kdtree'], '.2f')} | "
            f"{_cell(r['rmse_attitude_kdtree'], '.3f')} | {_cell(r['rmse_mass_kg_kdtree'], '.2f')}"
            f" | {_cell(r['rmse_mass_rate_kg_s_kdtree'], '.2f')} | "
            f"{_cell(r['fuel_used_kg'], '.1f')} / {_cell(r['fuel_planned_kg'], '.1f')} | "
            f"{_cell(r['touchdown_speed_m_s'], '.3f')} | {_cell(r['miss_distance_m'], '.3f')} |"
        )
    lines += touchdown
    lines += replan_table(rows)
    lines += ["", "Scheduling (over all the set's steps from release to touchdown):", ""]
    lines += timing_table(rows)
    (out / "table2.md").write_text("\n".join(lines) + "\n")
    with (out / "table2.csv").open("w", newline="") as stream:
        writer = csv.writer(stream)
        keys = [k for _t, k, _p, _f in COLUMNS]
        writer.writerow(
            ["input_set", "wind", "r_0", "episodes", "landed"]
            + [f"{k}" for k in keys]
            + [f"paper_{k}" for k in keys]
            + list(EXTRA)
        )
        for r in rows:
            writer.writerow(
                [
                    r["input_set"],
                    r["wind"],
                    " ".join(f"{x:g}" for x in r["r_0"]),
                    r["episodes"],
                    r["landed"],
                ]
                + [r[k] for k in keys]
                + [r["paper"].get(k) for k in keys]
                + [r[k] for k in EXTRA]
            )


def timing_table(rows: list[dict]) -> list[str]:
    """Command age, deadline misses, stale ticks, rate and lateness of each input set."""
    lines = [
        "| input set | command age p50 / p95 / max (ticks) | same (ms) | steps at age 0 / <= 1 "
        "| deadline misses | clock deadline misses | stale ticks | rate (sim s / wall s) "
        "| simulator lateness (s) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        f = figures_of_histogram(r["command_age_histogram"], 1.0 / _publish_hz())
        ticks = " / ".join(_cell(v, ".0f") for v in (f.p50_ticks, f.p95_ticks, f.max_ticks))
        ms = " / ".join(_cell(v, ".1f") for v in (f.p50_ms, f.p95_ms, f.max_ms))
        share = f"{_cell(100 * f.share(0), '.1f')} % / {_cell(100 * f.share(1), '.1f')} %"
        sums = [("n/a" if r[k] is None else str(r[k])) for k in TIMING_SUMS]
        lines.append(
            f"| {r['input_set']} | {ticks} | {ms} | {share} | {' | '.join(sums)} | "
            f"{_cell(r['effective_rate'], '.2f')} | {_cell(r['sim_lateness_s'], '.2f')} |"
        )
    return lines


def _publish_hz() -> float:
    return float(files.node_parameters("sim")["publish_hz"])


def tof_label(scenarios) -> str:
    """The times of flight a campaign's input sets fly, in a word."""
    values = [s.time_of_flight_s for s in scenarios]
    if all(v is None for v in values):
        return "searched"
    paper = [s.paper.t_f_guidance_s for s in scenarios]
    if all(v is not None and v == p for v, p in zip(values, paper, strict=True)):
        return "the paper's (" + ", ".join(sorted({f"{v:g} s" for v in values})) + ")"
    return "as the scenario files say"


def describe(args: dict, *, n_sets: int, wall_s: float | None = None) -> str:
    """Which experiment a campaign was: mode, rate, clock, profile, GNC, t_f, latency."""
    mode = args["mode"]
    text = f"{n_sets} input sets x {args['episodes']} episodes, mode {mode}"
    if mode == "fast":
        text += f" x{args['rate']:g}"
        text += " (free clock)" if args.get("free_clock") else " (clock waits for the controller)"
    words = args.get("gnc_words") or (
        f"gnc {args.get('gnc') or 'paper'}, allocation {args.get('allocation') or 'slsqp'}, "
        f"reference {args.get('reference') or 'kdtree'}"
    )
    text += (
        f", profile {args.get('profile') or DEFAULT_PROFILE}, {words}, "
        f"time of flight {args.get('tof_flown') or args.get('tof', 'scenario')}"
    )
    if args.get("latency"):
        text += f", injected command age {args['latency']} (seed {args.get('latency_seed', 0)})"
    if wall_s is not None:
        text += f"; wall time {wall_s:.0f} s on {_cpu_count()} cores"
    return text


def compare(dirs: list[Path]) -> str:
    """The comparison table of finished campaigns (``campaign.json`` in each folder)."""
    runs = []
    for folder in dirs:
        path = folder / "campaign.json"
        if not path.is_file():
            raise ValueError(f"{folder}: no campaign.json (not a finished campaign folder)")
        runs.append(json.loads(path.read_text()))
    modes = [r["args"]["mode"] for r in runs]
    ref = modes.index(RunMode.REALTIME.value) if RunMode.REALTIME.value in modes else 0
    order = [ref] + [i for i in range(len(runs)) if i != ref]
    runs = [runs[i] for i in order]
    dirs = [dirs[i] for i in order]
    names = [f"{chr(ord('A') + i)}" for i in range(len(runs))]
    lines = ["Campaigns compared (A is the reference):", ""]
    for name, run, folder in zip(names, runs, dirs, strict=True):
        n_sets = len(run["rows"])
        lines.append(f"- {name}: {describe(run['args'], n_sets=n_sets)} ({folder.name})")
    lines.append("")
    cols = ["landed"] + [t for t, _k, _f in COMPARED] + ["command age p50 / p95 / max (ticks)"]
    lines.append("| input set | " + " | ".join(f"{c}: {' / '.join(names)}" for c in cols) + " |")
    lines.append("|---|" + "---|" * len(cols))
    by_set = [{row["input_set"]: row for row in run["rows"]} for run in runs]
    sets = [row["input_set"] for row in runs[0]["rows"]]
    for name in sets:
        rows = [table.get(name) for table in by_set]
        cells = [" / ".join("-" if r is None else f"{r['landed']}/{r['episodes']}" for r in rows)]
        for _t, key, fmt in COMPARED:
            cells.append(" / ".join("-" if r is None else _cell(r.get(key), fmt) for r in rows))
        ages = []
        for r in rows:
            if r is None:
                ages.append("-")
                continue
            f = figures_of_histogram(merge_histograms([r.get("command_age_histogram")]), 1.0)
            ages.append(" ".join(_cell(v, ".0f") for v in (f.p50_ticks, f.p95_ticks, f.max_ticks)))
        cells.append(" / ".join(ages))
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def summary_figure(rows: list[dict], path: Path, header: str = "") -> None:
    """Our RMSEs beside the paper's, one panel per quantity; ``header`` (the table's first line,
    which names the experiment) above them."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    keys = [  # (key, title, y-axis title)
        ("rmse_position_m", "position", "RMSE r (m)"),
        ("rmse_velocity_m_s", "velocity", "RMSE v (m/s)"),
        ("rmse_attitude", "attitude", "RMSE of |q err| (quaternion distance)"),
        ("rmse_mass_kg", "mass", "RMSE m (kg)"),
    ]
    fig, axes = plt.subplots(1, len(keys), figsize=(4.2 * len(keys), 3.9))
    x = np.arange(len(rows))
    for ax, (key, title, unit) in zip(axes, keys, strict=True):
        ax.bar(x - 0.2, [r[key] for r in rows], 0.4, label="ours")
        ax.bar(x + 0.2, [r["paper"].get(key, np.nan) for r in rows], 0.4, label="paper")
        ax.set_xticks(x, [r["input_set"].replace("table2-", "#") for r in rows])
        ax.set(title=f"{title} RMSE", xlabel="input set (Table 2 row)", ylabel=unit)
    axes[0].legend()
    if header:
        fig.suptitle("\n".join(textwrap.wrap(header, 150)), fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.compare:
        try:
            table = compare([d.resolve() for d in args.compare])
        except (ValueError, KeyError, json.JSONDecodeError) as exc:
            print(f"campaign: {exc}", file=sys.stderr)
            return 2
        (args.compare[0] / "compare.md").write_text(table)
        print(table)
        return 0
    names = PRESETS[args.preset]
    if args.sets:
        wanted = [s.strip() for s in args.sets.split(",") if s.strip()]
        unknown = [s for s in wanted if s not in names]
        if unknown:
            print(f"campaign: --sets names {unknown} not in preset {args.preset}", file=sys.stderr)
            return 2
        names = wanted
    if args.episodes < 1 or args.jobs < 1:
        print("campaign: --episodes and --jobs must be >= 1", file=sys.stderr)
        return 2
    try:
        if args.latency and args.mode == RunMode.REALTIME.value:
            raise ValueError("--latency injects a command age in lockstep or fast mode")
        gnc = load_gnc(args.gnc)
        config = gnc.controller_config(load_profile(args.profile or DEFAULT_PROFILE).name)
        flown = [
            gnc.apply(
                load_scenario(name).with_time_of_flight(args.tof), config, time_of_flight=args.tof
            )
            for name in names
        ]
        for name in names:
            resolve_latency(args.latency, set_name=name)
        args.tof_flown = tof_label(flown)
        args.gnc_words = _gnc_words(args, args.profile or DEFAULT_PROFILE)
    except (ConfigError, ValueError) as exc:
        print(f"campaign: {exc}", file=sys.stderr)
        return 2
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    out = (args.out or ROOT / "runs" / f"campaign-{args.preset}-{args.mode}-{stamp}").resolve()
    (out / "logs").mkdir(parents=True, exist_ok=True)
    progress = Progress(len(names) * args.episodes)
    start = time.monotonic()
    base = rosenv.pick_domain_id()
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        futures = [
            pool.submit(run_set, name, args, out, rosenv.pick_domain_id(base + 7 * i), progress)
            for i, name in enumerate(names)
        ]
        results = [f.result() for f in futures]
    wall = time.monotonic() - start
    rows = aggregate(results)
    header = "Table 2 campaign: " + describe(vars(args), n_sets=len(names), wall_s=wall)
    write_tables(rows, out, header)
    summary_figure(rows, out / "table2.png", header)
    if not args.no_figures:
        for name in names:
            subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "lander_analysis",
                    "report",
                    str(out / f"{name}.mcap"),
                    "--out",
                    str(out / "figures" / name),
                ],
                stdout=subprocess.DEVNULL,
                check=False,
            )
    (out / "campaign.json").write_text(
        json.dumps(
            {
                "args": {k: (str(v) if isinstance(v, Path) else v) for k, v in vars(args).items()},
                "wall_time_s": wall,
                "rows": rows,
                "results": results,
            },
            indent=2,
            default=str,
        )
    )
    print((out / "table2.md").read_text())
    failures = campaign_failures(results, out / "logs")
    if failures:
        print(f"campaign: {len(failures)} failure(s):")
        for line in failures:
            print(f"  {line}")
    print(f"campaign: {progress.landed}/{progress.total} landed in {wall:.0f} s; results in {out}")
    return 0 if progress.landed == progress.total else 1


def replan_table(rows: list[dict]) -> list[str]:
    """In-flight re-planning per input set: re-plans used and not used, the guidance's CPU per
    re-plan, the position RMSE against the path in force and against the first plan, and the
    worst touchdown of the set."""
    lines = [
        "",
        "Re-planning (mean per episode; worst episode of the set where it says max):",
        "",
        "| input set | re-plans | failed or late | guidance CPU per re-plan mean / max (ms) "
        "| RMSE r vs path in force / first plan (m) | miss max (m) | touchdown speed max (m/s) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['input_set']} | {_cell(r['replans'], '.1f')} | "
            f"{_cell(r['replans_failed'], '.1f')} | {_cell(r['replan_cpu_mean_ms'], '.1f')} / "
            f"{_cell(r['replan_cpu_max_ms_max'], '.1f')} | "
            f"{_cell(r['rmse_position_m_in_force'], '.3f')} / {_cell(r['rmse_position_m'], '.3f')}"
            f" | {_cell(r['miss_distance_m_max'], '.3f')} | "
            f"{_cell(r['touchdown_speed_m_s_max'], '.3f')} |"
        )
    return lines


def _gnc_words(args, profile: str) -> str:
    """``gnc NAME, allocation A, reference R, attitude T``: what the controller flies, the GNC's
    choices with --allocation and --reference over them (profile: its name or path)."""

    gnc = load_gnc(args.gnc)
    overrides = {}
    if args.allocation:
        overrides["allocation_method"] = args.allocation
    if args.reference:
        overrides["reference_mode"] = args.reference
    if getattr(args, "replan_hz", None) is not None:
        overrides["replan_hz"] = float(args.replan_hz)
    config = gnc.controller_config(load_profile(profile).name, overrides)
    replan = "no re-planning"
    if config.replan_hz > 0.0:
        replan = f"re-plan {config.replan_hz:g} Hz" + (
            f" and at {config.replan_error_m:g} m error" if config.replan_error_m > 0.0 else ""
        )
    return (
        f"gnc {gnc.name}, allocation {config.allocation_method.value}, reference "
        f"{config.reference_mode.value}, attitude {config.attitude_reference.value}, {replan}"
    )


def _cpu_count() -> int:
    import os

    return os.cpu_count() or 1
