"""The one way this project's nodes run: spin until SIGINT/SIGTERM, exit 0."""
import sys

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor


def spin_node(node_class, args=None, config_errors=(), name=None, run=None):
    """Create `node_class()`, spin it, stop cleanly on SIGINT/SIGTERM; return the exit status.

    Parameters
    ----------
    node_class : callable
        Makes the node (after ``rclpy.init``). A ``close()`` method, if it
        has one, runs before ``destroy_node()``.
    args : list of str, optional
        Command-line arguments for ``rclpy.init``.
    config_errors : tuple of exception types
        Raised for bad start-up parameters: printed as one line, status 2.
    name : str, optional
        Prefix of that line (default: the class name).
    run : callable, optional
        ``run(node, executor)`` in place of ``executor.spin()`` (own main loops).
    """
    rclpy.init(args=args)
    node = None
    try:
        node = node_class()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        if run is None:
            executor.spin()
        else:
            run(node, executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except config_errors as exc:
        print(f'{name or node_class.__name__}: {exc}', file=sys.stderr)
        return 2
    except Exception:
        if rclpy.ok():
            raise
        # SIGINT/SIGTERM shut the context down under us (mid start-up or
        # mid-publish, an RCLError): a clean stop.
    finally:
        if node is not None:
            if hasattr(node, 'close'):
                node.close()
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
