"""Fixtures for tests that run ROS nodes: a fresh DDS domain per test, a test node."""
import itertools
import os

import pytest

from needle_experiments.background_node import BackgroundNode

_domains = itertools.count()


@pytest.fixture
def domain_id():
    """A ROS_DOMAIN_ID for this test alone (1..200; spread by PID across concurrent runs)."""
    return 1 + (os.getpid() * 7 + next(_domains)) % 200


@pytest.fixture
def test_node(domain_id):
    """A spinning rclpy node (``.node``) on this test's domain."""
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    n = BackgroundNode('test_probe', domain_id)
    yield n
    n.close()
