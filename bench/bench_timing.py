"""The scheduling each mode gives, side by side: fly one scenario in several modes of the node
graph (``run_all.py``, one after the other) and print, per run, the command-age distribution,
the controller's deadline misses, the fast clock's deadline misses, stale ticks, the effective
rate (simulated s per wall s), in realtime the simulator's lateness, and what the run cost: the
CPU time of all its processes (run_all and every node) per episode, and its wall time per
episode, start-up included.

    .venv/bin/python bench/bench_timing.py --scenario table2-1 --episodes 2
    .venv/bin/python bench/bench_timing.py --runs realtime fast:10 fast:20 free:10 lockstep

A run is ``MODE`` or ``MODE:RATE``; ``free:RATE`` is fast mode with the clock running free of the
controller (``--free-clock``), as it did before the clock waited. ``--baseline DIR`` flies every
run a second time, just after, from the checkout in DIR (another revision of this project, with
its own ``src`` and ``config``, on this environment's interpreter and interfaces), so the two are
measured side by side under the same load. The runs leave the bridge out, as campaigns do.
``--busy N`` keeps N busy processes (``while True: pass``) running beside the runs, to see
what a loaded machine does to each (two on this project's two cores), and ``--gnc`` picks the
GNC flown. Each run also prints its landings as they are judged at touchdown: speed, tilt,
horizontal miss and propellant used against planned (mean and worst episode).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from lander_analysis.timing import figures_of_histogram, merge_histograms  # noqa: E402


def run(spec: str, args, folder: Path, tree: Path = ROOT) -> dict:
    mode, _, rate = spec.partition(":")
    argv = [
        sys.executable, str(tree / "bringup" / "run_all.py"), "--scenario", args.scenario,
        "--episodes", str(args.episodes), "--summary-json", str(folder / f"{spec}.json"),
        "--record", str(folder / f"{spec.replace(':', '_')}.mcap"), "--quiet", "--no-bridge",
        "--gnc", args.gnc,
    ]  # fmt: skip
    if mode == "free":
        argv += ["--mode", "fast", "--free-clock"]
    else:
        argv += ["--mode", mode]
    if rate:
        argv += ["--rate", rate]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    wall0 = time.monotonic()
    env = None
    if tree != ROOT:  # the other checkout's sources first
        env = {**os.environ, "PYTHONPATH": str(tree / "src")}
    subprocess.run(argv, capture_output=True, text=True, check=False, cwd=tree, env=env)
    wall_s = time.monotonic() - wall0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)  # run_all and the nodes it reaped
    cpu_s = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    path = folder / f"{spec}.json"
    summary = json.loads(path.read_text()) if path.is_file() else {"episodes": []}
    return {**summary, "_cpu_s": cpu_s, "_wall_s": wall_s}


def line(spec: str, summary: dict) -> str:
    eps = summary["episodes"]
    if not eps:
        return f"{spec:12s} failed (no summary)"
    hist = merge_histograms(e.get("command_age_histogram") for e in eps)
    f = figures_of_histogram(hist, 1.0 / 60.0)
    share = f"{100 * f.share(0):5.1f} % at 0, {100 * f.share(1):5.1f} % <= 1"

    def total(key: str) -> str:
        values = [e.get(key) for e in eps]
        return "n/a" if any(v is None for v in values) else str(sum(values))

    rates = [e["effective_rate"] for e in eps if e.get("effective_rate") is not None]
    late = [e["sim_lateness_s"] for e in eps if e.get("sim_lateness_s") is not None]
    landed = sum(1 for e in eps if e.get("landed"))
    return (
        f"{spec:12s} landed {landed}/{len(eps)}  age p50/p95/max {f.p50_ticks:.0f}/"
        f"{f.p95_ticks:.0f}/{f.max_ticks:.0f} ({share})  misses {total('deadline_misses')}"
        f"  clock misses {total('clock_deadline_misses')}  stale {total('stale_ticks')}"
        f"  rate x{sum(rates) / max(len(rates), 1):.2f}"
        + (f"  behind {sum(late) / len(late):.2f} s" if late else "")
        + f"  CPU {summary['_cpu_s'] / len(eps):.1f} s, wall {summary['_wall_s'] / len(eps):.1f} s"
        " per episode\n" + " " * 13 + touchdown(eps)
    )


def touchdown(eps: list[dict]) -> str:
    """The landings as judged at touchdown: mean and worst (largest) of each figure."""

    def ratio(e: dict) -> float | None:
        used, planned = e.get("fuel_used_kg"), e.get("fuel_planned_kg")
        return used / planned if used is not None and planned else None

    eps = [{**e, "fuel_used_over_planned": ratio(e)} for e in eps]

    def figure(key: str, fmt: str) -> str:
        values = [e[key] for e in eps if e.get(key) is not None]
        if not values:
            return "n/a"
        return f"{sum(values) / len(values):{fmt}} (worst {max(values):{fmt}})"

    return (
        f"touchdown speed {figure('touchdown_speed_m_s', '.2f')} m/s, "
        f"tilt {figure('touchdown_tilt_deg', '.1f')} deg, "
        f"miss {figure('miss_horizontal_m', '.3f')} m, "
        f"fuel/plan {figure('fuel_used_over_planned', '.3f')}"
    )


def busy(count: int) -> list[subprocess.Popen]:
    """``count`` processes that keep a core busy until killed."""
    return [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(count)]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default="table2-1")
    p.add_argument("--episodes", type=int, default=2)
    p.add_argument(
        "--runs", nargs="+", default=["realtime", "fast:10", "fast:20", "free:10", "lockstep"]
    )
    p.add_argument("--gnc", default="paper", help="the GNC flown (default: the paper's)")
    p.add_argument("--busy", type=int, default=0, metavar="N",
                   help="keep N busy processes running beside the runs")  # fmt: skip
    p.add_argument("--out", type=Path, default=None, help="keep the recordings here")
    p.add_argument("--baseline", type=Path, default=None,
                   help="also fly every run from this checkout, right after")  # fmt: skip
    args = p.parse_args(argv)
    if args.baseline is not None and not (args.baseline / "bringup" / "run_all.py").is_file():
        p.error(f"--baseline: {args.baseline} is not a checkout of this project")
    if args.busy < 0:
        p.error(f"--busy: expected 0 or more processes, got {args.busy}")
    print(
        f"{args.scenario}, gnc {args.gnc}, {args.episodes} episodes a run, "
        f"{args.busy} busy processes beside, load average {os.getloadavg()[0]:.1f} at the start",
        flush=True,
    )
    loaders = busy(args.busy)
    try:
        with tempfile.TemporaryDirectory() as tmp:
            folder = args.out or Path(tmp)
            folder.mkdir(parents=True, exist_ok=True)
            for spec in args.runs:
                print(line(spec, run(spec, args, folder)), flush=True)
                if args.baseline is not None:
                    (folder / "baseline").mkdir(exist_ok=True)
                    base = run(spec, args, folder / "baseline", args.baseline.resolve())
                    print(line(f"{spec} (baseline)", base), flush=True)
    finally:
        for loader in loaders:
            loader.kill()
            loader.wait()
    return 0


if __name__ == "__main__":
    sys.exit(main())
