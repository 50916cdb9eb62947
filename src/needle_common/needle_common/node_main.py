"""Run a node process: clean shutdown on SIGINT and SIGTERM, exit 2 on bad configuration.

After a signal the node's ``on_shutdown()`` (if it has one) runs while the ROS
context is still up, so it can still publish a final zero command; then the
node is destroyed and the process exits 0. A managed (lifecycle) node takes its
shutdown transition instead, which runs its ``on_shutdown(state)`` callback.
"""
import gc
import signal
import sys
import threading

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.lifecycle import LifecycleNodeMixin
from rclpy.signals import SignalHandlerOptions

from .param_spec import ConfigError


def multi_threaded():
    """rclpy's MultiThreadedExecutor with 2 threads: for nodes off the latency path."""
    return MultiThreadedExecutor(num_threads=2)


#: The executors a node process may spin, fastest first. Measured here (rclpy
#: 7.1.5, 100 Hz messages): the multi-threaded one delays subscription callbacks
#: by 20 ms (median) to 200 ms (p99) after the message arrived; the
#: single-threaded one by 0.2 ms (median), < 1 ms (p99). The EventsExecutor
#: (C++, rclpy.experimental) spends a third less CPU per callback than the
#: single-threaded one, but re-runs a pending coroutine at once: a node whose
#: action execute callback awaits (the controller) would spin a core on it
#: (84 % CPU measured), so such a node takes SingleThreadedExecutor.
#: Callbacks of the single-threaded ones must never block.
EVENTS, SINGLE_THREADED, MULTI_THREADED = EventsExecutor, SingleThreadedExecutor, multi_threaded


def run(node_factory, args=None, executor=MULTI_THREADED) -> int:
    """Create the node, spin it with ``executor()`` until SIGINT/SIGTERM, shut it
    down; return the exit code."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    node = None
    code = 0
    try:
        node = node_factory()
        # After start-up the process holds about 90 000 objects (rclpy, numpy, scipy); a
        # full collection scans them all: 24 ms on a quiet host, several times that on a
        # busy one, enough to starve a 100 ms watchdog. Frozen, later collections skip them.
        gc.collect()
        gc.freeze()
        spinner = executor()
        spinner.add_node(node)
        while not stop.is_set() and rclpy.ok():
            spinner.spin_once(timeout_sec=0.05)
    except ConfigError as exc:
        name = node.get_name() if node else getattr(node_factory, '__name__', 'node')
        print(f'[{name}] configuration error: {exc}', file=sys.stderr, flush=True)
        code = 2
    except ExternalShutdownException:
        pass
    finally:
        if node is not None:
            if code == 0:
                _shut_down(node)
            node.destroy_node()
        rclpy.try_shutdown()
    return code


def _shut_down(node) -> None:
    """A node's own shutdown, while the context is up: ``on_shutdown()``, or for a
    managed node its shutdown transition (from any primary state but finalized)."""
    if isinstance(node, LifecycleNodeMixin):
        try:
            node.trigger_shutdown()
        except RuntimeError as exc:     # rclpy's RCLError: finalized already, or in a transition
            print(f'[{node.get_name()}] no shutdown transition: {exc}', file=sys.stderr, flush=True)
        return
    shutdown = getattr(node, 'on_shutdown', None)
    if shutdown:
        shutdown()


def main_for(node_factory, executor=MULTI_THREADED):
    """A console_scripts entry point running ``node_factory`` (see :func:`run`)."""
    def main(args=None):
        sys.exit(run(node_factory, args, executor))
    return main
