"""``python bringup/campaign.py``: campaigns of many episodes, on this machine or a Ray cluster.

Presets:

- ``table2``: the paper's campaign, 6 input sets x ``--episodes`` episodes; each input set is
  one job (its episodes flown by one graph or one worker). The result folder holds one recording
  per input set (graph engine), the per-episode figures, ``table2.md`` / ``table2.csv`` laid out
  like the paper's Table 2 with the paper's numbers beside ours and the scheduling each set got
  (command age, deadline misses, rate), a summary figure and ``campaign.json``. The input sets
  fly the paper's times of flight (13 s and 14 s, their ``paper.t_f_guidance_s``); ``--tof
  searched`` flies the fuel-optimal one the guidance finds instead;
- ``envelope``: ``--episodes`` scenarios drawn from an envelope file (``--envelope``, default
  ``config/envelopes/envelope.yaml``) with ``--seed``; each draw is a job, its scenario file in
  ``scenarios/`` flies again with ``run_all.py --scenario FILE``. The report
  (:mod:`lander_bringup.envelope_report`): ``envelope.md``, ``envelope.csv``, the map of release
  points and the histograms.

Engines (``--engine``): ``graph``, ``run_all.py``'s node graph (``--mode``), or ``offline``,
:mod:`lander_bringup.offline`'s in-process episode (lockstep order). Backends (``--backend``):
``local`` worker processes (``--jobs``), or ``ray``: actors on the Ray cluster at
``--address`` (:mod:`lander_bringup.backends`). Every finished job leaves its result file in the
folder at once, so ``--resume DIR`` finishes an interrupted campaign without flying a finished
job again (:mod:`lander_bringup.store`). ``--latency`` injects a command age (graph: lockstep or
fast mode; ``from:DIR``: each input set the ages of its own recording in the campaign folder
DIR, e.g. a realtime campaign).

    python bringup/campaign.py --compare RUN_DIR_A RUN_DIR_B [...]

sets Table 2 campaigns side by side (landed, RMSE, command age), the realtime one as the
reference column, and writes ``compare.md`` into the first folder.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from datetime import datetime
from pathlib import Path

from lander_analysis.timing import figures_of_histogram, merge_histograms
from lander_bringup import envelope_report
from lander_bringup.backends import BACKENDS, dispatch, make_pool
from lander_bringup.cli import HelpFormatter, campaign_failures, description
from lander_bringup.envelope import (
    DEFAULT_ENVELOPE,
    draw,
    load_envelope,
    scenario_of,
    scenario_yaml,
)
from lander_bringup.jobs import DONE, ENGINES, Job, write_scenario
from lander_bringup.run import add_timing_options, resolve_latency
from lander_bringup.store import ResultStore
from lander_control.config import AllocationMethod, ControllerConfig, ReferenceMode
from lander_control.gnc import DEFAULT_GNC, GncSelection, load_gnc
from lander_core import files
from lander_core.profile import DEFAULT_PROFILE, load_profile
from lander_core.scenario import TimeOfFlight, load_scenario
from lander_core.types import RunMode
from lander_core.validate import ConfigError

ROOT = Path(__file__).resolve().parents[2]
TABLE2_SETS = [f"table2-{i}" for i in range(1, 7)]
#: The presets and the input sets of each (an envelope draws its own).
PRESETS = {"table2": TABLE2_SETS, "envelope": []}
#: What ``--resume`` takes from the command line; everything else comes from the folder's plan.
EXECUTION_OPTIONS = ("backend", "address", "jobs", "cpus_per_worker", "retries", "no_figures")
EXIT_OK, EXIT_FAILED, EXIT_SETUP, EXIT_INTERRUPTED = 0, 1, 2, 130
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
    "miss_horizontal_m",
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
WORST = ("miss_distance_m", "miss_horizontal_m", "touchdown_speed_m_s", "replan_cpu_max_ms")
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
        help="set finished Table 2 campaigns side by side (the realtime one as the reference) "
        "instead of running one",
    )
    p.add_argument("--preset", choices=sorted(PRESETS), default="table2")
    p.add_argument(
        "--episodes",
        type=int,
        default=20,
        help="table2: episodes per input set; envelope: scenarios drawn",
    )
    p.add_argument(
        "--mode",
        choices=RunMode.names(),
        default=None,
        help="graph engine's mode (default fast); the offline engine flies in lockstep order",
    )
    p.add_argument(
        "--rate",
        type=float,
        default=files.node_parameters("sim")["time_factor"],
        help="time factor of --mode fast",
    )
    p.add_argument(
        "--jobs",
        type=int,
        default=None,
        help="workers, each flying one job at a time (local: 1; ray: the cluster's CPUs "
        "divided by --cpus-per-worker)",
    )
    add_timing_options(p)
    p.add_argument(
        "--free-clock",
        action="store_true",
        help="graph engine, fast mode: /clock runs free of the controller",
    )
    p.add_argument("--profile", default=None, help="vehicle profile for every input set")
    p.add_argument(
        "--gnc",
        default=DEFAULT_GNC,
        help="GNC of every job: paper, improved (config/gnc/) or a YAML file; --allocation and "
        "--reference override its choices",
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
        help="graph engine: also start the standard-message bridge in every graph (left out by "
        "default: a campaign measures timing, and the bridge is one more process taking CPU)",
    )
    p.add_argument("--engine", choices=ENGINES, default="graph", help="what flies a job")
    p.add_argument("--backend", choices=BACKENDS, default="local", help="where the jobs run")
    p.add_argument("--address", default=None, help="--backend ray: the cluster's HOST:PORT")
    p.add_argument(
        "--cpus-per-worker", type=float, default=1.0, help="--backend ray: CPUs each worker holds"
    )
    p.add_argument(
        "--retries", type=int, default=2, help="times a job lost with its worker is flown again"
    )
    p.add_argument(
        "--resume",
        type=Path,
        default=None,
        metavar="DIR",
        help="finish the campaign of this result folder (its plan; only the options of where "
        "and how many workers are taken from the command line)",
    )
    p.add_argument("--seed", type=int, default=0, help="envelope: seed of the draws")
    p.add_argument(
        "--envelope",
        default=DEFAULT_ENVELOPE,
        help="envelope: the distribution (a config/envelopes name or a YAML file)",
    )
    return p


class Progress:
    """One progress line over all episodes of all jobs (thread-safe)."""

    def __init__(self, total: int, done: int = 0, landed: int = 0) -> None:
        self.total, self.done, self.landed = total, done, landed
        self._lock = threading.Lock()
        self._start = time.monotonic()
        self._tty = sys.stderr.isatty()

    def episode(self, landed: bool) -> None:
        with self._lock:
            self.done += 1
            self.landed += int(landed)
            width = 30
            filled = int(width * self.done / max(self.total, 1))
            line = (
                f"[{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} episodes, "
                f"{self.landed} landed, {time.monotonic() - self._start:.0f} s"
            )
            sys.stderr.write(("\r" + line) if self._tty else (line + "\n"))
            if self._tty and self.done == self.total:
                sys.stderr.write("\n")
            sys.stderr.flush()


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
        "Touchdown (mean over the input set's episodes; miss: the settled centre of mass from the "
        "target, horizontally, mean / worst episode):",
        "",
        "| input set | landed | speed (m/s) | vertical (m/s) | horizontal (m/s) | tilt (deg) "
        "| largest tilt in flight (deg) | miss horizontal (m) | fuel used / planned |",
        "|---|---|---|---|---|---|---|---|---|",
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
            f" | {_cell(r['miss_horizontal_m'], '.3f')} / "
            f"{_cell(r['miss_horizontal_m_max'], '.3f')}"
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
    """Which experiment a campaign was: what it flew, engine or mode, rate, clock, profile, GNC,
    allocation, reference, t_f, latency (``args``: its options, :func:`experiment_of`)."""
    if args.get("preset") == "envelope":
        text = f"{args['episodes']} draws of {args.get('envelope')!r} with seed {args.get('seed')}"
    else:
        text = f"{n_sets} input sets x {args['episodes']} episodes"
    mode = args["mode"]
    if args.get("engine") == "offline":
        text += ", engine offline (lockstep order)"
    else:
        text += f", mode {mode}"
        if mode == "fast":
            text += f" x{args['rate']:g}"
            clock = "free clock" if args.get("free_clock") else "clock waits for the controller"
            text += f" ({clock})"
    words = args.get("gnc_words") or (
        f"gnc {args.get('gnc') or DEFAULT_GNC}, allocation {args.get('allocation') or 'slsqp'}, "
        f"reference {args.get('reference') or 'kdtree'}"
    )
    text += (
        f", profile {args.get('profile') or DEFAULT_PROFILE}, {words}, time of flight "
        f"{args.get('tof_flown') or args.get('tof', TimeOfFlight.SCENARIO.value)}"
    )
    if args.get("latency"):
        text += f", injected command age {args['latency']} (seed {args.get('latency_seed', 0)})"
    if wall_s is not None:
        text += f"; wall time {wall_s:.0f} s on {_cores()} cores"
    return text


def experiment_of(plan: dict) -> dict:
    """What a campaign folder's ``campaign.json`` says was flown: the plan's options (a folder
    written before campaigns kept a plan has its command line, ``args``, instead)."""
    return plan["options"] if "options" in plan else plan["args"]


def compare(dirs: list[Path]) -> str:
    """The comparison table of finished Table 2 campaigns (``campaign.json`` in each folder)."""
    runs = []
    for folder in dirs:
        path = folder / "campaign.json"
        if not path.is_file():
            raise ValueError(f"{folder}: no campaign.json (not a finished campaign folder)")
        run = json.loads(path.read_text())
        if experiment_of(run).get("preset", "table2") != "table2":
            raise ValueError(f"{folder}: not a Table 2 campaign (--compare sets only those)")
        if "rows" not in run:
            raise ValueError(f"{folder}: the campaign has not finished (--resume it first)")
        runs.append(run)
    modes = [experiment_of(r)["mode"] for r in runs]
    ref = modes.index(RunMode.REALTIME.value) if RunMode.REALTIME.value in modes else 0
    order = [ref] + [i for i in range(len(runs)) if i != ref]
    runs = [runs[i] for i in order]
    dirs = [dirs[i] for i in order]
    names = [f"{chr(ord('A') + i)}" for i in range(len(runs))]
    lines = ["Campaigns compared (A is the reference):", ""]
    for name, run, folder in zip(names, runs, dirs, strict=True):
        n_sets = len(run["rows"])
        lines.append(f"- {name}: {describe(experiment_of(run), n_sets=n_sets)} ({folder.name})")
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


# --- planning ----------------------------------------------------------------------------------


def experiment_options(args) -> dict:
    """What the campaign flies (the plan keeps these; ``--resume`` reuses them). Raises
    ValueError for options that do not go together."""
    mode = args.mode
    if args.engine == "offline":
        if mode not in (None, RunMode.LOCKSTEP.value):
            raise ValueError(
                f"--mode {mode}: the offline engine flies in lockstep order; use --engine graph"
            )
        for flag, given in (("--free-clock", args.free_clock), ("--bridge", args.bridge)):
            if given:
                raise ValueError(f"{flag}: an option of the graph engine; use --engine graph")
        mode = RunMode.LOCKSTEP.value
    mode = mode or RunMode.FAST.value
    if args.latency and mode == RunMode.REALTIME.value:
        raise ValueError("--latency injects a command age in lockstep or fast mode, not realtime")
    if args.latency_seed < 0:
        raise ValueError(f"--latency-seed must be >= 0, got {args.latency_seed}")
    return {
        "preset": args.preset,
        "episodes": args.episodes,
        "engine": args.engine,
        "mode": mode,
        "rate": args.rate,
        "profile": args.profile,
        "allocation": args.allocation,
        "reference": args.reference,
        "replan_hz": args.replan_hz,
        "sets": args.sets,
        "gnc": args.gnc,
        "tof": args.tof,
        "latency": args.latency,
        "latency_seed": args.latency_seed,
        "free_clock": args.free_clock,
        "bridge": args.bridge,
        "seed": args.seed,
        "envelope": args.envelope,
    }


def plan_jobs(options: dict) -> list[Job]:
    """Every job of the campaign, in order (raises ConfigError/ValueError for bad options).
    Also sets ``options["tof_flown"]``: the times of flight the jobs fly, in words."""
    if options["episodes"] < 1:
        raise ValueError(f"--episodes must be >= 1, got {options['episodes']}")
    common = {
        key: options[key]
        for key in ("engine", "mode", "rate", "profile", "allocation", "reference", "gnc")
    }
    common.update(
        free_clock=options.get("free_clock", False),
        bridge=options.get("bridge", False),
        replan_hz=options.get("replan_hz"),
    )
    if options["preset"] == "envelope":
        return _envelope_jobs(options, common)
    names = PRESETS[options["preset"]]
    if options["sets"]:
        wanted = [s.strip() for s in options["sets"].split(",") if s.strip()]
        unknown = [s for s in wanted if s not in names]
        if unknown:
            raise ValueError(f"--sets names {unknown} not in preset {options['preset']}")
        names = wanted
    tof = options.get("tof", TimeOfFlight.SCENARIO.value)
    flown = []
    for name in names:  # what each input set's controller flies (the GNC may set its own t_f)
        scenario = load_scenario(name).with_time_of_flight(tof)
        gnc, config = _controller(options, scenario.profile_name(options["profile"]))
        flown.append(gnc.apply(scenario, config, time_of_flight=tof))
    for name in names:  # a from: model names a recording per input set: each must be there
        resolve_latency(options["latency"], set_name=name)
    options["tof_flown"] = tof_label(flown)
    options["gnc_words"] = _gnc_words(gnc, config)
    graph = options["engine"] == "graph"
    return [
        Job(
            id=name,
            scenario=name,
            episodes=options["episodes"],
            tof=tof,
            latency=options["latency"],
            latency_seed=options.get("latency_seed", 0),
            record=f"{name}.mcap" if graph else None,
            **common,
        )
        for name in names
    ]


def _envelope_jobs(options: dict, common: dict) -> list[Job]:
    if options["seed"] < 0:
        raise ValueError(f"--seed must be >= 0, got {options['seed']}")
    envelope = load_envelope(options["envelope"])
    tof = TimeOfFlight(options.get("tof", TimeOfFlight.SCENARIO.value))
    if tof is TimeOfFlight.PAPER:
        raise ValueError(
            "--tof paper: an envelope draw has no paper figures; fly the envelope's time of "
            "flight (--tof scenario) or the searched one (--tof searched)"
        )
    if tof is TimeOfFlight.SEARCHED:  # written into every draw's file, which flies it again
        envelope = dataclasses.replace(envelope, base={**envelope.base, "time_of_flight_s": None})
    first = scenario_of(envelope, draw(envelope, options["seed"], 0))
    gnc, config = _controller(options, first.profile_name(options["profile"]))
    fixed = gnc.apply(first, config, time_of_flight=tof).time_of_flight_s  # the GNC may set it
    options["tof_flown"] = "searched" if fixed is None else f"{float(fixed):g} s"
    options["gnc_words"] = _gnc_words(gnc, config)
    if options["latency"]:
        resolve_latency(options["latency"], set_name=envelope.name)
    jobs = []
    for index in range(options["episodes"]):
        d = draw(envelope, options["seed"], index)
        jobs.append(
            Job(
                id=d.name,
                scenario=f"{d.name}.yaml",
                scenario_text=scenario_yaml(
                    envelope, d, latency=options["latency"], gnc=options["gnc"]
                ),
                episodes=1,
                latency=d.latency or options["latency"],
                latency_seed=d.latency_seed,
                record=f"recordings/{d.name}.mcap" if options["engine"] == "graph" else None,
                meta={"draw": d.summary()},
                **common,
            )
        )
    return jobs


def _controller(options: dict, profile: str) -> tuple[GncSelection, ControllerConfig]:
    """The campaign's GNC and the controller it flies with a profile (by name): the GNC's
    choices with ``--allocation`` and ``--reference`` over them."""
    gnc = load_gnc(options["gnc"] or DEFAULT_GNC)
    overrides = {
        key: options[option]
        for key, option in (("allocation_method", "allocation"), ("reference_mode", "reference"))
        if options[option]
    }
    if options.get("replan_hz") is not None:
        overrides["replan_hz"] = float(options["replan_hz"])
    return gnc, gnc.controller_config(load_profile(profile).name, overrides)


def _gnc_words(gnc: GncSelection, config: ControllerConfig) -> str:
    """``gnc NAME, allocation A, reference R, attitude T, re-planning``: what the controller
    flies."""
    replan = "no re-planning"
    if config.replan_hz > 0.0:
        replan = f"re-plan {config.replan_hz:g} Hz" + (
            f" and at {config.replan_error_m:g} m error" if config.replan_error_m > 0.0 else ""
        )
    return (
        f"gnc {gnc.name}, allocation {config.allocation_method.value}, reference "
        f"{config.reference_mode.value}, attitude {config.attitude_reference.value}, {replan}"
    )


def _cores() -> int:
    return os.cpu_count() or 1


# --- running -----------------------------------------------------------------------------------


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.compare:
        try:
            table = compare([d.resolve() for d in args.compare])
        except (ValueError, KeyError, json.JSONDecodeError) as exc:
            print(f"campaign: {exc}", file=sys.stderr)
            return EXIT_SETUP
        (args.compare[0] / "compare.md").write_text(table)
        print(table)
        return EXIT_OK
    try:
        store, options, jobs, execution = _prepare(args)
    except (ConfigError, ValueError, FileNotFoundError) as exc:
        print(f"campaign: {exc}", file=sys.stderr)
        return EXIT_SETUP
    pending = store.pending(jobs)
    known = store.results(jobs)
    already = [r for r in known.values() if r.get("status") == DONE]
    progress = Progress(
        sum(j.episodes for j in jobs),
        done=sum(len(r["episodes"]) for r in already),
        landed=sum(1 for r in already for e in r["episodes"] if e.get("landed")),
    )
    print(
        f"campaign: {len(jobs)} jobs ({len(jobs) - len(pending)} already done), engine "
        f"{options['engine']}, backend {execution['backend']}; results in {store.folder}",
        file=sys.stderr,
    )

    def on_result(result: dict, blobs: dict) -> None:
        store.write_result(result, blobs)
        if result["status"] != DONE:
            print(f"\ncampaign: job {result['id']}: {result['status']}: {result['reason']}",
                  file=sys.stderr)  # fmt: skip
        for episode in result.get("episodes", []):
            progress.episode(bool(episode.get("landed")))

    start = time.monotonic()
    pool = None
    # SIGTERM ends a campaign as Ctrl-C does: its workers and their graphs are stopped, the run
    # is recorded as interrupted, and --resume finishes it (else the workers went on flying).
    # Both are set here, as run_all sets them: a SIGINT ignored by whatever started the campaign
    # (a parent that ignores it passes that on) must still stop it.
    previous = {s: signal.signal(s, _terminated) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        if pending:
            pool = make_pool(
                execution["backend"],
                jobs=execution["jobs"],
                out_dir=store.folder,
                address=execution["address"],
                cpus_per_worker=execution["cpus_per_worker"],
            )
            dispatch(pool, pending, on_result, retries=execution["retries"])
    except KeyboardInterrupt:
        for s in (signal.SIGINT, signal.SIGTERM):  # a second one does not cut the clean-up
            signal.signal(s, signal.SIG_IGN)
        if pool is not None:
            pool.close(kill=True)
        _record_run(store, execution, time.monotonic() - start, interrupted=True)
        done = len([r for r in store.results(jobs).values() if r.get("status") == DONE])
        print(
            f"\ncampaign: interrupted; {done} of {len(jobs)} jobs done. Finish with: "
            f"python bringup/campaign.py --resume {store.folder}",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    except (RuntimeError, ValueError) as exc:
        if pool is not None:
            pool.close(kill=True)
        print(f"campaign: {exc}", file=sys.stderr)
        return EXIT_SETUP
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    if pool is not None:
        pool.close()
    wall = _record_run(store, execution, time.monotonic() - start, interrupted=False)
    results = store.results(jobs)
    if options["preset"] == "envelope":
        return _envelope_report(store, options, execution, jobs, results, wall)
    return _table2_report(store, options, execution, jobs, results, wall)


def _prepare(args) -> tuple[ResultStore, dict, list[Job], dict]:
    execution = {key: getattr(args, key) for key in EXECUTION_OPTIONS}
    if execution["jobs"] is not None and execution["jobs"] < 1:
        raise ValueError(f"--jobs must be >= 1, got {execution['jobs']}")
    if execution["retries"] < 0:
        raise ValueError(f"--retries must be >= 0, got {execution['retries']}")
    if args.resume is not None:
        store = ResultStore(args.resume)
        plan = store.read_plan()
        options = plan["options"]
        jobs = [Job.from_dict(j) for j in plan["jobs"]]
        return store, options, jobs, execution
    options = experiment_options(args)
    jobs = plan_jobs(options)
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    folder = args.out or ROOT / "runs" / f"campaign-{options['preset']}-{options['engine']}-{stamp}"
    store = ResultStore(folder)
    if store.plan_path.is_file():
        raise ValueError(f"{store.folder} holds a campaign already: --resume it, or pick --out")
    store.folder.mkdir(parents=True, exist_ok=True)
    for job in jobs:
        write_scenario(job, store.folder)
    store.write_plan(options, jobs, runs=[])
    return store, options, jobs, execution


def _terminated(signum, frame) -> None:
    raise KeyboardInterrupt  # the campaign's interrupted path


def _record_run(store: ResultStore, execution: dict, wall_s: float, *, interrupted: bool) -> float:
    """Add this run to the plan's list of runs; returns the campaign's total wall time."""
    runs = store.read_plan().get("runs", [])
    runs.append({**execution, "wall_time_s": wall_s, "interrupted": interrupted,
                 "cores": _cores()})  # fmt: skip
    store.update_plan(runs=runs)
    return sum(r["wall_time_s"] for r in runs)


def _exit_code(result: dict) -> int:
    """``run_all.py``'s exit status for what a job did: 0 all landed, 1 not, 2 not flown."""
    if result.get("status") != DONE:
        return 2
    return 0 if all(e.get("landed") for e in result.get("episodes", [])) else 1


def _print_failures(per_set: list[dict]) -> None:
    failures = campaign_failures(per_set)
    if failures:
        print(f"campaign: {len(failures)} failure(s):")
        for line in failures:
            print(f"  {line}")


def _table2_report(store, options, execution, jobs, results, wall) -> int:
    out = store.folder
    per_set = []
    for job in jobs:
        result = results.get(job.id, {"status": "missing", "reason": "no result", "episodes": []})
        per_set.append(
            {
                "name": job.scenario,
                "exit_code": _exit_code(result),
                "episodes": result.get("episodes", []),
                "status": result.get("status"),
                "reason": result.get("reason", ""),
            }
        )
    rows = aggregate(per_set)
    header = "Table 2 campaign: " + describe(options, n_sets=len(jobs), wall_s=wall)
    write_tables(rows, out, header)
    summary_figure(rows, out / "table2.png", header)
    if not execution["no_figures"]:
        for job in jobs:
            if job.record and (out / job.record).is_file():
                subprocess.run(
                    [sys.executable, "-m", "lander_analysis", "report", str(out / job.record),
                     "--out", str(out / "figures" / job.scenario)],
                    stdout=subprocess.DEVNULL,
                    check=False,
                )  # fmt: skip
    store.update_plan(wall_time_s=wall, rows=rows, results=per_set)
    print((out / "table2.md").read_text())
    _print_failures(per_set)
    total = sum(j.episodes for j in jobs)
    landed = sum(1 for r in per_set for e in r["episodes"] if e.get("landed"))
    print(f"campaign: {landed}/{total} landed in {wall:.0f} s; results in {out}")
    return EXIT_OK if landed == total else EXIT_FAILED


def replan_table(rows: list[dict]) -> list[str]:
    """In-flight re-planning per input set: re-plans used and not used, the guidance's CPU per
    re-plan, the position RMSE against the path in force and against the first plan, and the
    worst touchdown of the set."""
    lines = [
        "",
        "Re-planning (mean per episode; worst episode of the set where it says max):",
        "",
        "| input set | re-plans | failed or late | guidance CPU per re-plan mean / max (ms) "
        "| RMSE r vs path in force / first plan (m) | miss max, horizontal / 3D (m) "
        "| touchdown speed max (m/s) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['input_set']} | {_cell(r['replans'], '.1f')} | "
            f"{_cell(r['replans_failed'], '.1f')} | {_cell(r['replan_cpu_mean_ms'], '.1f')} / "
            f"{_cell(r['replan_cpu_max_ms_max'], '.1f')} | "
            f"{_cell(r['rmse_position_m_in_force'], '.3f')} / {_cell(r['rmse_position_m'], '.3f')}"
            f" | {_cell(r['miss_horizontal_m_max'], '.3f')} / "
            f"{_cell(r['miss_distance_m_max'], '.3f')} | "
            f"{_cell(r['touchdown_speed_m_s_max'], '.3f')} |"
        )
    return lines


def _envelope_report(store, options, execution, jobs, results, wall) -> int:
    out = store.folder
    envelope = load_envelope(options["envelope"])
    rows = envelope_report.draw_rows(jobs, results)
    summary = envelope_report.summarise(rows)
    header = "Envelope campaign: " + describe(options, n_sets=len(jobs), wall_s=wall)
    (out / "envelope.md").write_text(envelope_report.markdown(rows, summary, header))
    envelope_report.write_csv(rows, out / "envelope.csv")
    envelope_report.figures(rows, envelope.target_pos_m, out, header)
    store.update_plan(wall_time_s=wall, summary=summary)
    print((out / "envelope.md").read_text())
    not_flown = [
        {"name": job.id, "exit_code": 2, "episodes": [], "reason": r.get("reason", "no result")}
        for job in jobs
        if (r := results.get(job.id, {})).get("status") != DONE
    ]  # the draws' outcomes are findings, listed above; what was not flown is a failure
    _print_failures(not_flown)
    print(f"campaign: {len(jobs)} draws in {wall:.0f} s; results in {out}")
    return EXIT_OK if not not_flown else EXIT_FAILED
