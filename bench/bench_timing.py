"""The scheduling each mode gives, side by side: fly one scenario in several modes of the node
graph (``run_all.py``, one after the other) and print, per run, the command-age distribution,
the controller's deadline misses, the fast clock's deadline misses, stale ticks, the effective
rate (simulated s per wall s) and, in realtime, the simulator's lateness.

    .venv/bin/python bench/bench_timing.py --scenario table2-1 --episodes 2
    .venv/bin/python bench/bench_timing.py --runs realtime fast:10 fast:20 free:10 lockstep

A run is ``MODE`` or ``MODE:RATE``; ``free:RATE`` is fast mode with the clock running free of the
controller (``--free-clock``), as it did before the clock waited. Start two busy processes first
(``python3 -c 'while 1: pass' &`` twice) to see what a loaded machine does to each.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from lander_analysis.timing import figures_of_histogram, merge_histograms  # noqa: E402


def run(spec: str, args, folder: Path) -> dict:
    mode, _, rate = spec.partition(":")
    argv = [
        sys.executable, str(ROOT / "bringup" / "run_all.py"), "--scenario", args.scenario,
        "--episodes", str(args.episodes), "--summary-json", str(folder / f"{spec}.json"),
        "--record", str(folder / f"{spec.replace(':', '_')}.mcap"), "--quiet",
    ]  # fmt: skip
    if mode == "free":
        argv += ["--mode", "fast", "--free-clock"]
    else:
        argv += ["--mode", mode]
    if rate:
        argv += ["--rate", rate]
    subprocess.run(argv, capture_output=True, text=True, check=False)
    path = folder / f"{spec}.json"
    return json.loads(path.read_text()) if path.is_file() else {"episodes": []}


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
    )


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default="table2-1")
    p.add_argument("--episodes", type=int, default=2)
    p.add_argument(
        "--runs", nargs="+", default=["realtime", "fast:10", "fast:20", "free:10", "lockstep"]
    )
    p.add_argument("--out", type=Path, default=None, help="keep the recordings here")
    args = p.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.out or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        for spec in args.runs:
            print(line(spec, run(spec, args, folder)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
