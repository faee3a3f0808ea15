"""The one way the simulation's simple nodes run: spin until SIGINT/SIGTERM, exit 0."""
import rclpy
from rclpy.executors import ExternalShutdownException


def spin_node(node_class, args=None):
    """Create `node_class()`, spin it, and stop cleanly on SIGINT/SIGTERM."""
    rclpy.init(args=args)
    node = None
    try:
        node = node_class()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
