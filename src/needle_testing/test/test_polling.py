"""poll(): returns when the condition holds, fails after the timeout, reports its own stalls."""
import time

from needle_testing.polling import poll
import pytest


def test_returns_the_time_the_condition_first_held():
    start = time.monotonic()
    due = start + 0.05
    when, gap = poll(lambda: time.monotonic() >= due, start, 1.0)
    assert due <= when < due + 0.02
    assert 0.0 < gap < 0.02


def test_fails_after_the_timeout():
    start = time.monotonic()
    with pytest.raises(AssertionError, match='timed out'):
        poll(lambda: False, start, 0.05)
    assert 0.05 <= time.monotonic() - start < 0.5


def test_the_gap_is_the_longest_pause_between_polls():
    calls = []

    def slow_once():
        calls.append(time.monotonic())
        if len(calls) == 3:
            time.sleep(0.1)         # the poller stalled between two polls
        return len(calls) == 6

    _, gap = poll(slow_once, time.monotonic(), 2.0)
    assert 0.1 <= gap < 0.2
