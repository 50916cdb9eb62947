"""Timing a reaction from outside: poll a condition and see whether the poller itself stalled."""
import time


def poll(condition, start, timeout):
    """
    Poll ``condition()`` every ms until true; (monotonic time then, worst gap between polls) [s].

    The gap tells a caller whether this process was stalled while it timed
    (a host stall, not the reaction under test). AssertionError after
    ``timeout`` s from ``start`` (a monotonic time).
    """
    gap, last = 0.0, time.monotonic()
    while not condition():
        now = time.monotonic()
        gap, last = max(gap, now - last), now
        assert now - start < timeout, 'timed out'
        time.sleep(0.001)
    return time.monotonic(), gap
