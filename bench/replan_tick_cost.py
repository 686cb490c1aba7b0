"""What re-planning costs the controller's tick and the guidance, from a recording.

    .venv/bin/python bench/replan_tick_cost.py RUN.mcap

From the controller's timing reports (``ControlTiming``): the lateness of the ticks that sent a
re-plan (``requests_sent`` went up) against the other ticks, and of the tick after each (a
re-plan is asked from the tick and answered in a done-callback, so neither should be later than
the rest); from the recorded paths: the guidance process's CPU time per re-plan. A realtime
recording says most (in lockstep and fast mode the tick lateness is not wall-clock time).
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from lander_analysis.recording import decode_all, read_raw
from lander_msgs_py import topics

EVENT_TIMER = 0  # ControlTiming.EVENT_TIMER


def _figures(values_s: np.ndarray) -> str:
    if not values_s.size:
        return "none"
    ms = 1e3 * values_s
    return (
        f"{values_s.size} ticks, lateness p50 {np.percentile(ms, 50):.2f} ms, p95 "
        f"{np.percentile(ms, 95):.2f} ms, max {ms.max():.2f} ms"
    )


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("recording")
    args = p.parse_args(argv)
    raw = read_raw(args.recording, (topics.TIMING.name, topics.PATH.name))
    decoded = decode_all(raw)
    timing = [m for _t, m in decoded.get(topics.TIMING.name, [])]
    for episode in sorted({int(m.episode) for m in timing if m.episode}):
        reports = [m for m in timing if m.episode == episode and m.event == EVENT_TIMER]
        sent = np.array([m.requests_sent for m in reports])
        late = np.array([m.lateness_s for m in reports])
        asked = np.flatnonzero(np.diff(sent) > 0) + 1  # this tick sent one
        after = asked[asked + 1 < late.size] + 1
        rest = np.setdiff1d(np.arange(late.size), np.concatenate([asked, after]))
        modes = {m.mode for m in reports}
        print(f"episode {episode} ({', '.join(sorted(modes))}):")
        print(f"  ticks that sent a re-plan   {_figures(late[asked])}")
        print(f"  the tick after each         {_figures(late[after])}")
        print(f"  every other tick            {_figures(late[rest])}")
        if reports:
            print(
                f"  re-plans                    {reports[-1].replans} took over, "
                f"{reports[-1].replans_failed} failed or late"
            )
        cpu = np.array(
            [
                m.cpu_time_s
                for _t, m in decoded.get(topics.PATH.name, [])
                if m.replan and m.episode == episode
            ]
        )
        if cpu.size:
            print(
                f"  guidance CPU per re-plan    mean {1e3 * cpu.mean():.1f} ms, p95 "
                f"{1e3 * np.percentile(cpu, 95):.1f} ms, max {1e3 * cpu.max():.1f} ms "
                f"({cpu.size} re-plans served)"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
