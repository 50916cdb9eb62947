"""
Counters of the driver's command path, and the command watchdog's once-per-stop rule.

Clock-free: every call takes the caller's ``now`` [s], so the node judges ages on
the clock it chooses and a unit test on a clock of its own.
"""
import math
import threading


class CommandStats:
    """
    Counters of the command path.

    The totals go to diagnostics, the per-report ones set its level.
    """

    FIELDS = ('received', 'clamped', 'soft_limited', 'refused_non_finite', 'refused_stale',
              'ignored_inactive', 'ignored_no_clock', 'watchdog_stops')

    def __init__(self):
        self._lock = threading.Lock()
        self.total = dict.fromkeys(self.FIELDS, 0)
        self._reported = dict(self.total)
        # monotonic time of the last command passed to the master
        self.last_command = -math.inf
        self._moving = False                # the last command asked for motion
        self._watchdog_counted = True

    def count(self, field: str) -> None:
        with self._lock:
            self.total[field] += 1

    def zeroed(self) -> None:
        """
        Record that the master's request was zeroed: halt, deactivate, enable, recover.

        No watchdog stop follows.
        """
        with self._lock:
            self._moving = False

    def commanded(self, now: float, moving: bool) -> None:
        with self._lock:
            self.last_command = now
            self._moving = moving
            self._watchdog_counted = not moving

    def check_watchdog(self, now: float, timeout: float) -> bool:
        """
        Return True once per watchdog stop.

        The last command asked for motion and is ``timeout`` old.
        """
        with self._lock:
            if self._moving and not self._watchdog_counted and now - self.last_command >= timeout:
                self._watchdog_counted = True
                self.total['watchdog_stops'] += 1
                return True
        return False

    def since_report(self) -> dict:
        """Return the counts since the previous call."""
        with self._lock:
            out = {k: self.total[k] - self._reported[k] for k in self.FIELDS}
            self._reported = dict(self.total)
        return out
