"""Whether the drives follow the commands: the driver's status and its joint states.

A goal must not go on while its commands move nothing, or move the needle
unsupervised: the controller ends it when the driver reports motion disabled
(a fault, a halt, a lifecycle change: recovery never resumes an old goal), and
when the driver's status or joint states go stale for longer than the hold
timeout summed over the goal (a dead bus, a killed or stalled driver), so that
a driver that comes and goes cannot keep a goal alive.
"""
import math
from typing import Optional, Tuple


class DriverWatch:
    """The latest driver status and joint-state stamp, judged at a time ``now`` [s]."""

    def __init__(self, status_timeout, joint_timeout):
        self.status_timeout = status_timeout   # s
        self.joint_timeout = joint_timeout     # s
        self._status = None                    # (receipt time, motion enabled, reason)
        self._joint_stamp = -math.inf

    def on_status(self, received, motion_enabled, reason):
        self._status = (received, motion_enabled, reason)

    def on_joints(self, stamp):
        self._joint_stamp = max(self._joint_stamp, stamp)

    def problem(self, now) -> Optional[Tuple[bool, str]]:
        """None when the drives follow commands, else (disabled, why): ``disabled`` when the
        driver says motion is off (final for a goal), False when it is only silent or stale."""
        if self._status is None:
            return False, 'no driver status received'
        received, enabled, reason = self._status
        if now - received > self.status_timeout:
            return False, f'driver status silent for {now - received:.3f} s'
        if not enabled:
            return True, f'driver: motion disabled ({reason})'
        age = now - self._joint_stamp
        if age > self.joint_timeout:
            return False, (f'joint states stale: {age:.3f} s old' if math.isfinite(age)
                           else 'no joint states received')
        return None


class LossTimer:
    """Time spent with a problem, summed over a goal's life."""

    def __init__(self):
        self.total = 0.0           # s in finished spells
        self._since = None         # start of the current spell

    def update(self, now, lost):
        """Record whether the problem holds at ``now``; return the time summed so far [s]."""
        if lost and self._since is None:
            self._since = now
        elif not lost and self._since is not None:
            self.total += now - self._since
            self._since = None
        return self.total + (now - self._since if self._since is not None else 0.0)
