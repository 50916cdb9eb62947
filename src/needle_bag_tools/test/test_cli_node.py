"""cli_node without a ROS context: the QoS matched to a topic's publishers, hidden names, argv."""
from types import SimpleNamespace

from needle_bag_tools.cli_node import (
    adapted_qos, DURABILITY, is_hidden, RELIABILITY, split_ros_args)
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

STREAM = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)
BEST_EFFORT = QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.VOLATILE)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


def chosen(*offered, depth=100, reliability=None, durability=None):
    q = adapted_qos([SimpleNamespace(qos_profile=p) for p in offered], depth,
                    RELIABILITY.get(reliability), DURABILITY.get(durability))
    assert q.history == HistoryPolicy.KEEP_LAST
    return q.depth, q.reliability, q.durability


def test_qos_adapts_to_the_publishers():
    reliable, best_effort = ReliabilityPolicy.RELIABLE, ReliabilityPolicy.BEST_EFFORT
    volatile, latched = DurabilityPolicy.VOLATILE, DurabilityPolicy.TRANSIENT_LOCAL
    assert chosen(STREAM, depth=7) == (7, reliable, volatile)
    assert chosen(STREAM, BEST_EFFORT) == (100, best_effort, volatile)   # else no match
    assert chosen(LATCHED, LATCHED) == (100, reliable, latched)          # their latched samples
    assert chosen(LATCHED, STREAM) == (100, reliable, volatile)
    assert chosen() == (100, reliable, volatile)                         # no publisher yet
    assert chosen(BEST_EFFORT, reliability='reliable', durability='transient_local') == (
        100, reliable, latched)


def test_hidden_names():
    assert is_hidden('/controller/steer/_action/feedback') and is_hidden('/_private')
    assert not is_hidden('/estimator/tip_state') and not is_hidden('/tracker/raw_sample')


def test_own_arguments_apart_from_ros_args():
    argv = ['record', '-o', 'bag', '--ros-args', '-r', '__ns:=/rig', '--', '/needle/command']
    assert split_ros_args(argv) == (argv, ['-o', 'bag', '/needle/command'])
