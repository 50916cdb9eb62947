"""Fixtures for tests that run ROS nodes: a fresh DDS domain per test, a test node."""
import itertools
import os
import threading

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor

_domains = itertools.count()


@pytest.fixture
def domain_id():
    """A ROS_DOMAIN_ID for this test alone (1..200; spread by PID across concurrent runs)."""
    return 1 + (os.getpid() * 7 + next(_domains)) % 200


class TestNode:
    """An rclpy node in its own context and domain, spun in a background thread."""

    def __init__(self, domain_id):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node('test_probe', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self):
        while self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:  # context shut down while waiting
                break

    def close(self):
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self._thread.join(2)


@pytest.fixture
def test_node(domain_id):
    """A spinning rclpy node on this test's domain."""
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    n = TestNode(domain_id)
    yield n
    n.close()
