"""Run a node process: clean shutdown on SIGINT and SIGTERM, exit 2 on bad configuration.

After a signal the node's ``on_shutdown()`` (if it has one) runs while the ROS
context is still up, so it can still publish a final zero command; then the
node is destroyed and the process exits 0.
"""
import signal
import sys
import threading

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from .param_spec import ConfigError


def run(node_factory, args=None) -> int:
    """Create the node, spin it until SIGINT/SIGTERM, shut it down; return the exit code."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    node = None
    code = 0
    try:
        node = node_factory()
        executor = MultiThreadedExecutor(num_threads=2)
        executor.add_node(node)
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=0.05)
    except ConfigError as exc:
        name = node.get_name() if node else getattr(node_factory, '__name__', 'node')
        print(f'[{name}] configuration error: {exc}', file=sys.stderr, flush=True)
        code = 2
    except ExternalShutdownException:
        pass
    finally:
        if node is not None:
            shutdown = getattr(node, 'on_shutdown', None)
            if shutdown and code == 0:
                shutdown()
            node.destroy_node()
        rclpy.try_shutdown()
    return code


def main_for(node_factory):
    """A console_scripts entry point running ``node_factory``."""
    def main(args=None):
        sys.exit(run(node_factory, args))
    return main
