"""One run of the graph: start the children, connect, fly the episodes, stop everything."""

from __future__ import annotations

import signal
import time
from pathlib import Path

import rclpy
from rclpy.executors import SingleThreadedExecutor

from lander_bringup.orchestrator import EpisodeEnd, Orchestrator, SetupError
from lander_bringup.processes import ProcessGroup

#: Stop order: the controller first, the recorder last so it keeps everything up to the end.
STOP_ORDER = ["control", "sim", "guidance", "recorder"]
#: Wall time allowed on top of an episode's simulated timeout (planning, start-up).
EPISODE_SLACK_S = 60.0


def run_session(
    args,
    *,
    scenario,
    profile: str,
    record: Path,
    env: dict,
    log_dir: Path,
    commands: dict[str, tuple],
    run_token: str = "",
    links: tuple[tuple[str, str], ...] = (),
) -> tuple[list[EpisodeEnd], float]:
    """Fly ``args.episodes`` episodes; returns their ends and the wall time of the flying part."""
    start = time.monotonic()
    ends: list[EpisodeEnd] = []
    group = ProcessGroup(env, log_dir)
    previous_sigterm = signal.signal(signal.SIGTERM, _raise_interrupt)
    rclpy.init()
    node = Orchestrator(progress=not args.quiet, run_token=run_token, links=links)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        for name, (module, ros_args) in commands.items():
            group.start(name, module, ros_args)
        took = node.wait_connected(
            executor, recorder=True, timeout_s=args.connect_timeout, alive=group.check_alive
        )
        print(f"run_all: graph connected in {took:.2f} s", flush=True)
        speed = args.rate if args.mode == "fast" else 1.0
        timeout = scenario.episode.timeout_s / speed + EPISODE_SLACK_S
        if args.mode == "lockstep":
            timeout = scenario.episode.timeout_s * 5 + EPISODE_SLACK_S
        for episode in range(1, args.episodes + 1):
            end = node.run_episode(
                executor, episode, scenario="", timeout_s=timeout, alive=group.check_alive
            )
            ends.append(end)
            print(
                f"run_all: episode {episode}: {end.outcome.name.lower()} ({end.reason}) "
                f"after {end.t_s:.2f} s simulated, {end.wall_time_s:.1f} s wall",
                flush=True,
            )
    except SetupError as exc:
        raise RuntimeError(str(exc)) from exc
    finally:
        wall = time.monotonic() - start
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
        group.stop(order=STOP_ORDER)
        signal.signal(signal.SIGTERM, previous_sigterm)
    return ends, wall


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt
