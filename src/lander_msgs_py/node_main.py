"""The ``main()`` every node of the project shares: init, spin one executor, shut down cleanly.

SIGINT and SIGTERM end the spin with KeyboardInterrupt or ExternalShutdownException; a signal that
lands between two waits can also surface as an RCLError about an invalid context, which is a
shutdown too once ``rclpy.ok()`` is false. A bad parameter (ConfigError) exits with status 2 and a
message naming it. The node is destroyed on the way out whatever happened, so a node that holds a
resource (the recorder's file, the simulator's engine) releases it in ``destroy_node``.
"""

from __future__ import annotations

import sys
from collections.abc import Callable

from lander_core.validate import ConfigError
from lander_msgs_py import rosenv


def run_node(
    factory: Callable[[], object],
    name: str,
    args: list[str] | None = None,
    *,
    body: Callable[[object, object], int | None] | None = None,
    executor: Callable[[], object] | None = None,
) -> int:
    """Create the node with ``factory()`` and spin it on a SingleThreadedExecutor (or on
    ``executor()``) until stopped.

    With ``body``, ``body(node, executor)`` runs instead of the endless spin (a tool that does
    one job and exits); its return value is the exit status (None: 0). A stop by signal is
    status 0 either way.
    """
    rosenv.apply_defaults()
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    rclpy.init(args=args)
    node = None
    executor = (executor or SingleThreadedExecutor)()
    status = 0
    try:
        node = factory()
        executor.add_node(node)
        if body is None:
            executor.spin()
        else:
            status = body(node, executor) or 0
    except ConfigError as exc:
        print(f"{name}: {exc}", file=sys.stderr)
        status = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if rclpy.ok():
            raise
    finally:
        executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return status
