"""Campaign throughput: episodes per minute by engine, backend and number of workers, side by side.

Flies the same envelope draws (``--seed``) with every combination, one after the other in one
run: the offline engine, the lockstep graph and the fast graph; the local backend and a Ray
cluster this script starts on loopback (two CPUs, token authentication); one and two workers.
Prints, per combination: the wall time of the whole dispatch (worker start-up included), the
episodes per minute over it, the median worker time of one episode once its worker is up (the
first job of each worker, which pays the imports or the graph's start, left out), and the time
to the first result. Read the ratios: the machine's load is printed before and after. A warm-up
dispatch runs first and is not reported (``--warmup-episodes``: offline, one local worker), so
that the first combination does not pay for what the first run after a while reads from disk.

    python bench/bench_campaign.py [--offline-episodes 8] [--graph-episodes 4]
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

from lander_bringup.backends import dispatch, make_pool
from lander_bringup.campaign import build_parser, experiment_options, plan_jobs
from lander_bringup.jobs import DONE
from lander_bringup.store import ResultStore

#: (label, engine, mode) of the engines compared.
ENGINES = (("offline", "offline", "lockstep"), ("lockstep graph", "graph", "lockstep"),
           ("fast graph x10", "graph", "fast"))  # fmt: skip


def options(engine: str, mode: str, episodes: int, seed: int, envelope: str) -> dict:
    """The options ``campaign.py`` plans from, for this engine and mode (its own parser)."""
    argv = ["--preset", "envelope", "--episodes", str(episodes), "--seed", str(seed),
            "--envelope", envelope, "--engine", engine, "--rate", "10"]  # fmt: skip
    if engine == "graph":
        argv += ["--mode", mode]
    return experiment_options(build_parser().parse_args(argv))


def measure(backend: str, workers: int, opts: dict, address: str | None, root: Path) -> dict:
    folder = root / f"{opts['engine']}-{opts['mode']}-{backend}-{workers}"
    store = ResultStore(folder)
    folder.mkdir(parents=True)
    jobs = plan_jobs(opts)
    finished: list[tuple[float, dict]] = []
    start = time.monotonic()

    def on_result(result: dict, blobs: dict) -> None:
        store.write_result(result, blobs)
        finished.append((time.monotonic() - start, result))

    pool = make_pool(backend, jobs=workers, out_dir=store.folder, address=address,
                     cpus_per_worker=1.0)  # fmt: skip
    try:
        dispatch(pool, jobs, on_result, retries=0)
        wall = time.monotonic() - start
    finally:
        pool.close()
    done = [r for _, r in finished if r["status"] == DONE]
    by_worker: dict[tuple, list[dict]] = {}
    for result in done:
        by_worker.setdefault((result["worker"]["host"], result["worker"]["pid"]), []).append(result)
    steady = [r["wall_time_s"] for rs in by_worker.values() for r in rs[1:]]
    return {
        "episodes": len(done),
        "failed": len(finished) - len(done),
        "wall_s": wall,
        "per_min": 60.0 * len(done) / wall,
        "steady_episode_s": statistics.median(steady) if steady else float("nan"),
        "first_result_s": finished[0][0] if finished else float("nan"),
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--offline-episodes", type=int, default=8)
    p.add_argument("--graph-episodes", type=int, default=4)
    p.add_argument("--workers", default="1,2", help="comma-separated worker counts")
    p.add_argument("--backends", default="local,ray")
    p.add_argument("--engines", default="offline,lockstep graph,fast graph x10")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--envelope", default="envelope")
    p.add_argument(
        "--warmup-episodes", type=int, default=4,
        help="offline episodes on one local worker before measuring (0: none)",
    )  # fmt: skip
    args = p.parse_args(argv)
    workers = [int(w) for w in args.workers.split(",")]
    backends = args.backends.split(",")
    chosen = [e for e in ENGINES if e[0] in args.engines.split(",")]
    print(f"load average before: {os.getloadavg()}, {os.cpu_count()} cores")
    cluster = None
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-campaign-") as tmp:
        try:
            if "ray" in backends:
                from lander_bringup.ray_local import LocalRayCluster

                cluster = LocalRayCluster(num_cpus=max(workers))
                ray_env = ("RAY_AUTH_MODE", "RAY_AUTH_TOKEN", "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER")
                os.environ.update({k: cluster.env[k] for k in ray_env})
            if args.warmup_episodes > 0:
                warm = options("offline", "lockstep", args.warmup_episodes, args.seed,
                               args.envelope)  # fmt: skip
                measure("local", 1, warm, None, Path(tmp) / "warm-up")
                print(f"  warm-up: {args.warmup_episodes} offline episodes on one local worker "
                      "(not measured)", flush=True)  # fmt: skip
            for label, engine, mode in chosen:
                n = args.offline_episodes if engine == "offline" else args.graph_episodes
                opts = options(engine, mode, n, args.seed, args.envelope)
                for backend in backends:
                    for w in workers:
                        address = cluster.address if backend == "ray" else None
                        figures = measure(backend, w, opts, address, Path(tmp))
                        rows.append((label, backend, w, figures))
                        print(f"  {label:15s} {backend:5s} {w} worker(s): "
                              f"{figures['per_min']:.1f} episodes/min", flush=True)  # fmt: skip
        finally:
            if cluster is not None:
                left = cluster.stop()
                if left:
                    print(f"Ray processes killed after the stop timeout: {left}")
    print(f"load average after: {os.getloadavg()}")
    print()
    print(
        "| engine | backend | workers | episodes | wall (s) | episodes/min | steady s/episode "
        "| first result (s) |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for label, backend, w, f in rows:
        print(f"| {label} | {backend} | {w} | {f['episodes']}"
              + (f" ({f['failed']} failed)" if f["failed"] else "")
              + f" | {f['wall_s']:.1f} | {f['per_min']:.1f} | {f['steady_episode_s']:.2f} | "
              f"{f['first_result_s']:.1f} |")  # fmt: skip
    print()
    by_key = {(r[0], r[1], r[2]): r[3] for r in rows}
    for label, _engine, _mode in chosen:
        for w in workers:
            local, ray = by_key.get((label, "local", w)), by_key.get((label, "ray", w))
            if local and ray:
                print(f"{label}, {w} worker(s): ray / local episodes per minute = "
                      f"{ray['per_min'] / local['per_min']:.2f}")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
