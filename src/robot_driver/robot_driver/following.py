"""
Following monitor of one axis: whether the actual velocity follows the target sent.

Pure and clock-free, like the command shaper. The drive's profile generator
ramps to each target at the profile acceleration the master wrote, and its
feedback comes up to ``delay`` s after the target was sent (the RPDO after one
SYNC, the velocity in the TPDO of a later one). So the monitor ramps an
expected velocity to every target at that acceleration, and accepts any
actual velocity between the lowest and highest expected velocity of the last
``delay`` s, widened by ``tolerance``. Out of that band for longer than
``time_limit`` (judged on fresh feedback only) is a following error: a lost
or foreign RPDO, a drive that left its mode, a jammed or runaway shaft.
"""
import collections
import math
from typing import Optional


class FollowingMonitor:
    """Judges one axis's actual velocity against the targets sent to it."""

    def __init__(self, tolerance: float, time_limit: float, acceleration: float, delay: float):
        """Take ``tolerance`` [unit/s], ``time_limit``, ``delay`` [s], ``acceleration``."""
        self.tolerance = tolerance
        self.time_limit = time_limit
        self.acceleration = acceleration
        self.delay = delay
        self.reset(0.0, -math.inf)

    def reset(self, velocity: float, now: float) -> None:
        """Start again from ``velocity`` (the drive's, at enable or set-up)."""
        self.expected = velocity
        self._history = collections.deque([(now, velocity)])
        self._t = now
        self._out_since: Optional[float] = None
        self.error = 0.0

    def band(self) -> tuple:
        """(low, high) velocity the drive may have now."""
        values = [v for _, v in self._history]
        return min(values) - self.tolerance, max(values) + self.tolerance

    def update(self, now: float, target: float, actual: Optional[float]) -> Optional[str]:
        """
        Advance to ``now`` with the ``target`` sent; judge ``actual`` (None: no fresh feedback).

        Returns the reason once the error has lasted ``time_limit``, else None.
        """
        dt = max(0.0, now - self._t) if math.isfinite(self._t) else 0.0
        self._t = now
        step = self.acceleration * dt
        self.expected = min(max(target, self.expected - step), self.expected + step)
        self._history.append((now, self.expected))
        while len(self._history) > 1 and self._history[1][0] <= now - self.delay:
            self._history.popleft()
        if actual is None:
            return None
        low, high = self.band()
        self.error = max(low - actual, actual - high, 0.0)
        if not self.error:
            self._out_since = None
            return None
        if self._out_since is None:
            self._out_since = now
        if now - self._out_since >= self.time_limit:
            return (f'following error: actual velocity {actual:.6g} outside '
                    f'[{low:.6g}, {high:.6g}] for {now - self._out_since:.3f} s '
                    f'(tolerance {self.tolerance:.6g}, time {self.time_limit:.3f} s)')
        return None
