"""
Whether the drives follow the commands: the driver's status and its joint states.

A goal must not go on while its commands move nothing, or move the needle
unsupervised: the controller ends it when the driver reports motion disabled
(a fault, a halt, a lifecycle change: recovery never resumes an old goal), and
when the driver's status or joint states go stale for longer than the hold
timeout summed over the goal (a dead bus, a killed or stalled driver), so that
a driver that comes and goes cannot keep a goal alive.  A spell of staleness
counts from the last message that showed the drives following, so a goal ends
``hold_timeout`` after its driver died, however long the staleness took to
be noticed.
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

    def problem(self, now) -> Optional[Tuple[bool, str, float]]:
        """
        None when the drives follow commands, else (disabled, why, since).

        ``disabled`` when the driver says motion is off (final for a goal), False when it is only
        silent or stale; ``since`` [s] when the drives were last known to follow.
        """
        if self._status is None:
            return False, 'no driver status received', now
        received, enabled, reason = self._status
        if now - received > self.status_timeout:
            return False, f'driver status silent for {now - received:.3f} s', received
        if not enabled:
            return True, f'driver: motion disabled ({reason})', now
        age = now - self._joint_stamp
        if age > self.joint_timeout:
            if not math.isfinite(age):
                return False, 'no joint states received', now
            return False, f'joint states stale: {age:.3f} s old', self._joint_stamp
        return None


class LossTimer:
    """Time spent with a problem, summed over a goal's life."""

    def __init__(self):
        self.total = 0.0             # s in finished spells
        self._since = None           # start of the current spell
        self._ended = -math.inf      # end of the previous spell

    def update(self, now, since=None):
        """
        Record the problem at ``now``.

        ``since`` None when it does not hold, else the time [s] it began (not before the previous
        spell ended); the time summed so far.
        """
        if since is None:
            if self._since is not None:
                self.total += now - self._since
                self._since, self._ended = None, now
        elif self._since is None:
            self._since = min(max(since, self._ended), now)
        return self.total + (now - self._since if self._since is not None else 0.0)
