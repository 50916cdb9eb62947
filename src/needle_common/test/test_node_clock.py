"""Wall-clock events on a node's clock: unchanged on the system clock, aged on /clock time."""
import time
from types import SimpleNamespace

from needle_common.node_clock import on_node_clock
import pytest


class FakeClock:
    """An rclpy node clock: ROS time, following /clock (``active``) or the system clock."""

    def __init__(self, active, seconds=0.0):
        self.ros_time_is_active = active
        self.seconds = seconds

    def now(self):
        return SimpleNamespace(nanoseconds=int(self.seconds * 1e9))


def test_on_the_system_clock_a_wall_time_is_the_stamp():
    assert on_node_clock(FakeClock(False), 1.7e9 + 0.125) == 1.7e9 + 0.125


def test_on_clock_time_a_wall_time_keeps_its_age():
    stamp = on_node_clock(FakeClock(True, 1000.0), time.time() - 0.25)
    assert stamp == pytest.approx(999.75, abs=0.01)


def test_before_the_first_clock_message_there_is_no_stamp():
    assert on_node_clock(FakeClock(True, 0.0), time.time()) is None
