"""
ROS glue of the command-line nodes (record and echo here, the rig tool retract too).

- ``run_tool``: rclpy up with the tool's own SIGINT/SIGTERM handling (as
  ``needle_common.node_main`` does for the graph nodes), one single-threaded
  executor spun until a signal or until the tool says it is done, then the
  tool's ``finish(executor)`` while the context is still up (the recorder
  drains the messages already received and closes its bag there), exit 0.
- ``adapted_qos``: the subscription QoS matching the publishers a topic has,
  as ``ros2 bag record`` and ``ros2 topic echo`` choose it.
- ``split_ros_args``: the tool's own arguments apart from ``--ros-args ...``.
"""
import signal
import sys
import threading

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args

RELIABILITY = {'reliable': ReliabilityPolicy.RELIABLE,
               'best_effort': ReliabilityPolicy.BEST_EFFORT}
DURABILITY = {'volatile': DurabilityPolicy.VOLATILE,
              'transient_local': DurabilityPolicy.TRANSIENT_LOCAL}


def split_ros_args(argv=None):
    """(full argv for rclpy.init, the tool's own arguments without the program name)."""
    argv = list(sys.argv if argv is None else argv)
    return argv, remove_ros_args(args=argv)[1:]


def adapted_qos(publishers, depth, reliability=None, durability=None) -> QoSProfile:
    """
    Keep-last DEPTH QoS adapted to the publishers.

    Reliable unless a publisher is best effort (a reliable reader would not match it);
    transient-local only when every publisher is (to get their latched samples).
    RELIABILITY / DURABILITY (rclpy policies) override the choice.
    """
    offered = [p.qos_profile for p in publishers]
    if reliability is None:
        reliability = (ReliabilityPolicy.BEST_EFFORT
                       if any(q.reliability == ReliabilityPolicy.BEST_EFFORT for q in offered)
                       else ReliabilityPolicy.RELIABLE)
    if durability is None:
        durability = (DurabilityPolicy.TRANSIENT_LOCAL
                      if offered
                      and all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered)
                      else DurabilityPolicy.VOLATILE)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=reliability, durability=durability)


def is_hidden(topic: str) -> bool:
    """ROS hidden names: a token starting with '_' (e.g. /controller/steer/_action/feedback)."""
    return any(token.startswith('_') for token in topic.split('/'))


def run_tool(make_node, argv) -> int:
    """
    Run the node MAKE_NODE() builds until SIGINT/SIGTERM or ``node.done``; return the exit code.

    The node may define ``finish(executor)`` (runs after the loop, context still up) and
    ``exit_code`` (default 0).
    """
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    node = None
    try:
        node = make_node()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        try:
            while not stop.is_set() and not getattr(node, 'done', False) and rclpy.ok():
                executor.spin_once(timeout_sec=0.05)
        except ExternalShutdownException:
            pass
        finally:        # also after an error: the recorder must still close its bag
            finish = getattr(node, 'finish', None)
            if finish is not None:
                finish(executor)
        return getattr(node, 'exit_code', 0)
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
