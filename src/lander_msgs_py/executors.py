"""An executor for the nodes that nobody waits for: they let messages gather between waits.

rclpy's executors build their wait set anew for every wait, from every subscription, timer,
service and client of the node, in Python; for a node that takes a few hundred small messages a
second (the recorder in fast mode, about 8 per simulator tick, or the bringup that follows the
states) that costs more than the work itself. :class:`GatheringExecutor` sleeps
:data:`GATHER_S` before each wait, so one wait serves every message that arrived meanwhile.
Measured on a fast-mode run: the recorder's CPU per simulator tick fell from about 2.6 ms to
about 0.6 ms. It is for nodes off the critical path only: the simulator and the controller,
whose every message is waited for, keep the plain single-threaded executor.

A subscription still yields one message per wait: a node that must keep every message takes the
rest of its queue in its callback (the recorder does), and one that keeps only the latest lets
the older ones go.
"""

from __future__ import annotations

import time

from rclpy.executors import SingleThreadedExecutor

__all__ = ["BRINGUP_GATHER_S", "GATHER_S", "GatheringExecutor"]

#: Wall time messages gather before each wait, s: far less than anything waits for these
#: nodes, and far less than their queues hold at several hundred messages a second.
GATHER_S = 0.004
#: The same for a bringup that follows the latest state only (its episode loop turns once per
#: wait): it looks at the flight 50 times a second.
BRINGUP_GATHER_S = 0.02


class GatheringExecutor(SingleThreadedExecutor):
    """A single-threaded executor that lets messages gather for ``gather_s`` before each wait."""

    def __init__(self, *, gather_s: float = GATHER_S, **kwargs) -> None:
        super().__init__(**kwargs)
        self.gather_s = float(gather_s)

    def _wait_for_ready_callbacks(self, *args, **kwargs):
        time.sleep(self.gather_s)
        yield from super()._wait_for_ready_callbacks(*args, **kwargs)
