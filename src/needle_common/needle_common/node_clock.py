"""
Wall-clock times of events as stamps on a node's clock.

A node's clock is ROS time: the system clock, or with ``use_sim_time`` the
latest ``/clock`` message (zero until the first arrives). Every age and
timeout of stamped data in the graph is judged on the receiving node's
clock, so every stamp is on the publishing node's clock: an event timed on
the wall clock (a CAN frame's receive time, a tracker frame's measurement,
the sim plant's physics) is stamped with its age taken off the node clock's
present. The process's watchdogs of its own activity (replies awaited,
commands received, set-up retries) stay on the steady clock: a paused
``/clock`` must not hold a motor running or a dead link open.
"""
import time
from typing import Optional


def on_node_clock(clock, wall: float) -> Optional[float]:
    """
    Return the wall-clock time ``wall`` [s] on ``clock`` (an rclpy node clock) [s].

    Unchanged on the system clock; None while a ``/clock`` time has not come yet.
    """
    if not clock.ros_time_is_active:
        return wall
    now = clock.now().nanoseconds
    if now == 0:
        return None
    return now * 1e-9 - (time.time() - wall)
