"""The shared ``main()`` of every executable: init, spin one node, shut down cleanly."""

import sys

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor


def run_node(node_class, args=None):
    """
    Run one node until SIGINT/SIGTERM or an external shutdown.

    Parameters
    ----------
    node_class : callable
        Called with no arguments after ``rclpy.init``; returns the node.
    args : list of str or None
        Command line (defaults to ``sys.argv``); ``--ros-args ...`` is honoured.

    Returns
    -------
    int
        Process exit code (0 on a clean shutdown, 1 if the node failed to start).

    """
    rclpy.init(args=sys.argv if args is None else args)
    node = None
    code = 0
    try:
        node = node_class()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as exc:  # noqa: B902 - report any start-up failure, then exit 1
        if node is None:
            print(f'[{getattr(node_class, "__name__", "node")}] failed to start: {exc}',
                  file=sys.stderr)
            code = 1
        else:
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code
