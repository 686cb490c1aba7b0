"""The bridge's cost per message: how long its callbacks take for one state, one applied thrust
and one desired wrench (in one process, no DDS traffic; publishing included).

    .venv/bin/python bench/bench_bridge.py [--n 500]

Prints the median and 90th percentile per callback and, from the medians, the share of one core
the bridge takes at the simulator's 60 Hz and at its ``max_rate_hz`` cap.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=500, help="calls per callback")
    args = p.parse_args(argv)

    import rclpy
    from lander_msgs.msg import AppliedThrust

    from lander_core.types import FlightPhase, GuidancePath, VehicleState
    from lander_msgs_py.convert import path_to_msg, state_to_msg, wrench_to_msg

    rclpy.init(args=["--ros-args", "-p", "max_rate_hz:=0.0"])  # every message, for the timing
    from lander_viz.bridge_node import BridgeNode

    node = BridgeNode()
    nodes = 200
    node._on_path(
        path_to_msg(
            GuidancePath(
                t_s=np.linspace(0.0, 13.0, nodes),
                pos_world_m=np.linspace([40.0, 80.0, 100.0], [0.0, 0.0, 0.0], nodes),
                vel_world_m_s=np.zeros((nodes, 3)),
                accel_thrust_m_s2=np.zeros((nodes, 3)),
                mass_kg=np.linspace(2375.0, 1900.0, nodes),
                sigma_m_s2=np.zeros(nodes),
            )
        )
    )
    state = VehicleState(
        t_s=5.0, tick=300, pos_world_m=np.array([20.0, 40.0, 50.0]),
        vel_world_m_s=np.array([0.0, 0.0, -10.0]), q_world_body=np.array([0.0, 0.0, 0.0, 1.0]),
        omega_world_rad_s=np.zeros(3), mass_kg=2200.0, com_body_m=np.array([0.0, 0.0, -0.35]),
        phase=FlightPhase.FLYING,
    )  # fmt: skip
    state_msg = state_to_msg(state, episode=1)
    applied = AppliedThrust()
    applied.upper_n = np.full(4, 1000.0)
    applied.lower_n = np.full(4, 5000.0)
    wrench = wrench_to_msg(
        np.array([0.0, 0.0, 2e4]), np.array([100.0, 0.0, 0.0]), stamp=state_msg.header.stamp
    )
    medians = {}
    for name, callback, msg in (
        ("state", node._on_state, state_msg),
        ("applied", node._on_applied, applied),
        ("wrench", node._on_wrench, wrench),
    ):
        times = []
        for _ in range(args.n):
            start = time.perf_counter()
            callback(msg)
            times.append(time.perf_counter() - start)
        medians[name] = statistics.median(times)
        p90 = statistics.quantiles(times, n=10)[-1]
        print(f"{name:8s} p50 {medians[name] * 1e3:.3f} ms  p90 {p90 * 1e3:.3f} ms")
    per_tick = sum(medians.values())
    print(f"one simulator tick (one of each): {per_tick * 1e3:.3f} ms")
    print(f"share of one core at 60 Hz: {per_tick * 60:.1%}; at the default cap of 30 Hz: "
          f"{per_tick * 30:.1%}")  # fmt: skip
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
