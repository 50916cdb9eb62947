"""BackgroundNode runs calls in its spinning thread, where rclpy's clients must be used."""
import os
import threading

from needle_experiments.background_node import BackgroundNode
import pytest


@pytest.fixture
def background():
    node = BackgroundNode('background_test', int(os.environ.get('ROS_DOMAIN_ID', '0')))
    yield node
    node.close()


def test_a_call_runs_in_the_spinning_thread_and_returns_its_result(background):
    ran_in = background.in_spin_thread(threading.get_ident)
    assert ran_in == background._thread.ident != threading.get_ident()
    assert background.in_spin_thread(lambda a, b: a + b, 2, 3) == 5


def test_an_exception_of_the_call_reaches_the_caller(background):
    def fail():
        raise ValueError('bad value 7')
    with pytest.raises(ValueError, match='bad value 7'):
        background.in_spin_thread(fail)
