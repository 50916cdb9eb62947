"""
Run a node process: clean shutdown on SIGINT and SIGTERM, exit 2 on bad configuration.

Before ROS starts, the parameter files and ``-p`` rules of the command line are
checked whole against the node's name and parameter list
(:mod:`needle_common.param_files`); then ROS parses them (``rclpy.init``) and the
node validates the values as it declares them. A problem at any of these steps
ends the process with status 2 and one ``[node] configuration error:`` line per
problem on stderr, naming the file and line or the parameter; no traceback.

After a signal the node's ``on_shutdown()`` (if it has one) runs while the ROS
context is still up, so it can still publish a final zero command; then the
node is destroyed and the process exits 0. A managed (lifecycle) node takes its
shutdown transition instead, which runs its ``on_shutdown(state)`` callback.
"""
import gc
import os
import signal
import sys
import threading

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.lifecycle import LifecycleNodeMixin
from rclpy.signals import SignalHandlerOptions

from .param_files import ALLOW_EMPTY_ENV, check_arguments
from .param_spec import ConfigError


#: The executor every node process spins: rclpy's EventsExecutor (C++,
#: rclpy.experimental), the least CPU per callback of rclpy's executors (their
#: callback delays and CPU: docs/figures.md, "Where the time goes"). It re-runs a
#: pending coroutine at once and has one thread, so a callback that awaits or
#: waits (the controller's Steer execute, the tracker's ~/register) is served by
#: a second node on a SingleThreadedExecutor of its own. Callbacks must never block.
EVENTS = EventsExecutor


def _report(name: str, error) -> None:
    for line in str(error).splitlines() or ['']:
        print(f'[{name}] configuration error: {line}', file=sys.stderr, flush=True)


def start_ros(name: str, spec, args=None) -> bool:
    """
    Check the node's parameter arguments, then start ROS; False after reporting a problem.

    ``args`` is the whole command line (None: ``sys.argv``). An empty parameter file
    passes only with ``NEEDLE_ALLOW_EMPTY_PARAMS=1``.
    """
    argv = sys.argv if args is None else args
    try:
        check_arguments(argv, name, [p.name for p in spec],
                        allow_empty=os.environ.get(ALLOW_EMPTY_ENV) == '1')
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except ConfigError as exc:
        _report(name, exc)
        return False
    except _rclpy.RCLError as exc:       # the arguments ROS refuses (its message names the file)
        _report(name, f'ROS refused the arguments: {exc}')
        return False
    return True


def run(node_factory, name: str, spec, args=None, executor=EVENTS) -> int:
    """
    Run node ``name`` with parameter list ``spec``; return the exit code.

    Starts ROS (:func:`start_ros`), creates the node, spins it with ``executor()``
    until SIGINT/SIGTERM, then shuts it down.
    """
    if not start_ros(name, spec, args):
        return 2
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    node = None
    code = 0
    try:
        node = node_factory()
        # After start-up the process holds tens of thousands of objects (rclpy, numpy,
        # scipy); a full collection scans them all, long enough on a busy host to starve a
        # 100 ms watchdog. Frozen, later collections skip them.
        gc.collect()
        gc.freeze()
        spinner = executor()
        spinner.add_node(node)
        while not stop.is_set() and rclpy.ok():
            spinner.spin_once(timeout_sec=0.05)
    except ConfigError as exc:
        _report(node.get_name() if node else name, exc)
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
    """
    Run a node's own shutdown while the context is up.

    That is ``on_shutdown()``, or for a managed node its shutdown transition (from any
    primary state but finalized).
    """
    if isinstance(node, LifecycleNodeMixin):
        try:
            node.trigger_shutdown()
        except RuntimeError as exc:     # rclpy's RCLError: finalized already, or in a transition
            print(f'[{node.get_name()}] no shutdown transition: {exc}', file=sys.stderr,
                  flush=True)
        return
    shutdown = getattr(node, 'on_shutdown', None)
    if shutdown:
        shutdown()


def main_for(node_factory, name: str, spec, executor=EVENTS):
    """
    Return a console_scripts entry point running ``node_factory`` (see :func:`run`).

    ``name`` is the name the factory gives the node and ``spec`` every
    :class:`Param` it declares, at start-up or later: the parameter files are
    checked against them before the node exists.
    """
    def main(args=None):
        sys.exit(run(node_factory, name, spec, args, executor))
    return main
