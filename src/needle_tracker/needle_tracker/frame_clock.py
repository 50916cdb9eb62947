"""
When each tracker frame was measured, from the times its replies arrived.

The Aurora measures frames periodically (about 40 Hz) and numbers them; the
number need not step by one per frame. A frame's reply arrives after its
measurement by a delay that is never negative and jitters (waiting for the
next poll, transmission, host scheduling). So the receive times lie on or
above the line ``t = a + T n`` of the measurement times over frame numbers
``n``, and the frames received soonest lie on it: the clock fits that lower
envelope over a sliding window, the line below every point that minimises
the summed offsets (a linear programme whose optimum is the edge of the
points' lower convex hull above their mean frame number). The host clock's
drift against the Aurora's is absorbed in ``T``.

The window restarts when the counter does not increase (a restarted
counter), on :meth:`FrameClock.reset` (a link reopened) and when a frame
arrives earlier than a mature window's fit allows by more than
``reset_tolerance`` (a counter or clock jump). A window is mature once it
spans half its length; a young one fits its slope poorly, so it keeps the
period of the last mature one and fits only the offset, the least of its
points' (a frame earlier than its fit is the new least). After a jump, which
may have changed the counter's rate, or before any mature window, it fits
both from its own points. The first frames of a window are stamped with an
error up to the least of their delays.
"""
from collections import deque
import random
from typing import Optional, Tuple


def poll_wait(period: float, rng: random.Random) -> float:
    """
    Return the time from one poll to the next: uniform in [period / 2, 3 period / 2].

    Polls at a fixed period commensurate with the frame period (2 ms and 25 ms)
    see every frame at the same few phases: the least delay, and with it the
    envelope, stay up to a poll period above the measurement times. Dithered
    polls see every phase.
    """
    return period * rng.uniform(0.5, 1.5)


class FrameClock:
    """Measurement-time estimates of numbered periodic frames, in the receive times' clock."""

    def __init__(self, window: float = 5.0, reset_tolerance: float = 0.005):
        """Fit over the frames received within ``window`` s of the newest."""
        if not window > 0.0 or not reset_tolerance > 0.0:
            raise ValueError('window and reset_tolerance must be positive')
        self.window, self.reset_tolerance = window, reset_tolerance
        self.resets = 0
        self._points = deque()              # (frame number, receive time), numbers increasing
        self._line: Optional[Tuple[int, float, float]] = None   # (n0, t at n0, period)
        self._mature_period: Optional[float] = None
        self._refit_due = False             # the newest point is not in the fit yet

    @property
    def period(self) -> Optional[float]:
        """Return the time per frame number of the current fit [s]; None below two frames."""
        return self._line[2] if len(self._points) >= 2 else None

    def reset(self) -> None:
        """Forget the window (the counter restarts, e.g. the link was reopened)."""
        self._points.clear()
        self._line = None
        self._refit_due = False

    def stamp(self, frame_number: int, receive_time: float) -> float:
        """
        Estimate when frame ``frame_number``, its reply in at ``receive_time``, was measured.

        Feed each frame once, at its first reply; the estimate is never later than
        ``receive_time``. Once the window has a period (mature, or the last mature
        one's), the estimate comes from the line through the frames before this one:
        the fit that takes this one in (a pass over the window) is left to
        :meth:`refit`, which the caller runs once it has used the stamp, or the next
        call runs first.
        """
        self.refit()
        points = self._points
        if points and frame_number <= points[-1][0]:
            self.reset()
            self.resets += 1
        elif (points and self._mature(receive_time)
              and receive_time < self._at(frame_number) - self.reset_tolerance):
            self.reset()
            self.resets += 1
            self._mature_period = None
        points.append((frame_number, receive_time))
        while receive_time - points[0][1] > self.window:
            points.popleft()
        if self._line is None or (self._mature_period is None
                                  and not self._mature(receive_time)):
            self._fit()                     # no period yet: this frame's own points decide
        else:
            self._refit_due = True
        return min(self._at(frame_number), receive_time)

    def refit(self) -> None:
        """Fit the line through the window with the newest frame, if :meth:`stamp` left it."""
        if self._refit_due:
            self._refit_due = False
            self._fit()

    def _at(self, frame_number: int) -> float:
        """Return the fitted measurement time of ``frame_number``."""
        n0, t0, period = self._line
        return t0 + period * (frame_number - n0)

    def _mature(self, now: float) -> bool:
        """Tell whether the window, up to ``now``, spans half its length."""
        return now - self._points[0][1] >= self.window / 2

    def _fit(self) -> None:
        points = self._points
        n0, t0 = points[0]
        mature = self._mature(points[-1][1])
        if not mature and (self._mature_period is not None or len(points) == 1):
            period = self._mature_period or (self._line[2] if self._line else 0.0)
            offset = min(t - t0 - period * (n - n0) for n, t in points)
            self._line = (n0, t0 + offset, period)
            return
        hull = []                           # lower convex hull, left to right
        for n, t in points:
            x, y = n - n0, t - t0
            while len(hull) >= 2:
                (x1, y1), (x2, y2) = hull[-2], hull[-1]
                if (x2 - x1) * (y - y1) - (y2 - y1) * (x - x1) > 0.0:
                    break                   # a left turn: hull[-1] stays
                hull.pop()
            hull.append((x, y))
        mean = sum(n - n0 for n, _ in points) / len(points)
        for (x1, y1), (x2, y2) in zip(hull, hull[1:]):
            if x2 >= mean:
                break
        period = (y2 - y1) / (x2 - x1)
        self._line = (n0, t0 + y1 - period * x1, period)
        if mature:
            self._mature_period = period
