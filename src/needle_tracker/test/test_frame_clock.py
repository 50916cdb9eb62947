"""
The frame clock against simulated frames.

Frames are periodic, numbered with gaps and received late by a jittery delay
when polled; the counter restarts, the link is reopened, the counter jumps.
"""
import random

from needle_tracker.frame_clock import FrameClock, poll_wait
import numpy as np
import pytest

PERIOD = 0.025 * (1 + 80e-6)      # the Aurora's 40 Hz seen through a host clock 80 ppm off


def received(rng, n_frames, poll=0.002, t0=1000.0, number0=0, stall_probability=0.01):
    """
    Return (frame numbers, measurement times, receive times) of frames polled every ``poll`` s.

    Each frame is first read at the next poll after it was measured, plus a
    scheduling delay (exponential, 0.2 ms mean), now and then a stall of 5-30 ms.
    The counter steps by one, sometimes by two or three (frames it skipped).
    """
    steps = rng.choice([1, 2, 3], p=[0.9, 0.07, 0.03], size=n_frames)
    numbers = number0 + np.concatenate([[0], np.cumsum(steps[1:])])
    measured = t0 + PERIOD * (numbers - number0)
    delay = (rng.uniform(0.0, poll, n_frames) + rng.exponential(0.2e-3, n_frames)
             + (rng.random(n_frames) < stall_probability) * rng.uniform(5e-3, 30e-3, n_frames))
    return numbers, measured, measured + delay


def stamps(clock, numbers, receive):
    return np.array([clock.stamp(int(n), t) for n, t in zip(numbers, receive)])


def test_stamp_error_p99_well_under_a_millisecond_when_polled_fast():
    rng = np.random.default_rng(1)
    numbers, measured, receive = received(rng, 4000)
    clock = FrameClock(window=5.0)
    err = stamps(clock, numbers, receive) - measured
    settled = np.abs(err[200:])                   # after the first 5 s window
    p99 = np.percentile(settled, 99)
    raw_p99 = np.percentile(receive - measured, 99)
    print(f'stamp error p99 {p99 * 1e3:.3f} ms, max {settled.max() * 1e3:.3f} ms '
          f'(receive delay p99 {raw_p99 * 1e3:.3f} ms)')
    assert p99 < 0.5e-3 and settled.max() < 1e-3
    assert np.all(stamps(FrameClock(), numbers, receive) <= receive)      # never after receipt
    assert clock.period == pytest.approx(PERIOD, rel=1e-5)
    assert clock.resets == 0


def test_the_first_window_is_stamped_within_the_delays():
    rng = np.random.default_rng(2)
    numbers, measured, receive = received(rng, 200, stall_probability=0.0)
    err = stamps(FrameClock(), numbers, receive) - measured
    assert np.all(np.abs(err[10:]) < 2e-3)
    assert np.percentile(np.abs(err[40:]), 90) < 0.5e-3


@pytest.mark.parametrize('how', ['counter restarted', 'link reopened', 'counter jumped'])
def test_recovers_from_a_new_counter(how):
    rng = np.random.default_rng(3)
    a = received(rng, 400)
    gap = 3.0 if how == 'link reopened' else 0.0
    t_b = a[1][-1] + PERIOD + gap
    number0 = 0 if how != 'counter jumped' else int(a[0][-1]) + 5000
    b = received(rng, 400, t0=t_b, number0=number0)
    clock = FrameClock()
    stamps(clock, a[0], a[2])
    if how == 'link reopened':
        clock.reset()
    err = np.abs(stamps(clock, b[0], b[2]) - b[1])
    assert np.percentile(err[200:], 99) < 0.5e-3, how
    if how == 'counter jumped':                         # the rate may have changed: fitted anew
        assert np.all(err[5:] < 35e-3), how             # within the delays of the first frames
    else:                                               # the period kept, the offset fitted
        assert np.percentile(err[10:], 99) < 1e-3 and np.all(err[3:] < 3e-3), how
    assert clock.resets == (0 if how == 'link reopened' else 1)


def test_a_gap_longer_than_the_window_keeps_the_rate():
    rng = np.random.default_rng(4)
    numbers, measured, receive = received(rng, 800, stall_probability=0.0)
    keep = (measured < measured[0] + 6.0) | (measured > measured[0] + 15.0)   # 9 s unseen
    clock = FrameClock(window=5.0)
    err = stamps(clock, numbers[keep], receive[keep]) - measured[keep]
    after = np.flatnonzero(~keep)[-1] + 1 - np.count_nonzero(~keep)
    assert clock.resets == 0
    assert np.all(np.abs(err[after:]) < 2.5e-3)
    assert np.percentile(np.abs(err[after + 40:]), 99) < 0.5e-3


def test_a_mature_window_leaves_the_newest_frame_to_refit_or_to_the_next_stamp():
    """The node publishes between stamp() and refit(): the pass over the window is off the path."""
    rng = np.random.default_rng(6)
    numbers, measured, receive = received(rng, 400)
    receive[300] = measured[300] - 1e-3         # 1 ms below the line: it moves the fit
    explicit, implicit = FrameClock(window=5.0), FrameClock(window=5.0)
    for k, (n, t) in enumerate(zip(numbers, receive)):
        a, b = explicit.stamp(int(n), t), implicit.stamp(int(n), t)
        assert a == b                           # the next stamp() fits first when refit() was not
        if k == 300:
            period = explicit.period
            explicit.refit()
            assert explicit.period != period    # the fit had been left for refit()
        else:
            explicit.refit()


def first_replies(waits, n_frames=800, period=0.025, phase=0.0123):
    """Return (receive, measurement) times of frames every ``period`` s, polled after ``waits``."""
    t, out = 0.0, []
    for n in range(n_frames):
        measured = phase + period * n
        while t < measured:
            t += next(waits)
        out.append(t)
    return np.array(out), phase + period * np.arange(n_frames)


@pytest.mark.parametrize('dithered', [False, True])
def test_dithered_polls_see_every_phase_of_the_frames(dithered):
    rng = random.Random(5)
    waits = iter(lambda: poll_wait(0.002, rng) if dithered else 0.002, None)
    receive, measured = first_replies(waits)
    err = stamps(FrameClock(), np.arange(len(receive)), receive)[200:] - measured[200:]
    print(f"{'dithered' if dithered else 'fixed'} 2 ms polls: median stamp error "
          f'{np.median(err) * 1e3:.3f} ms')
    assert (np.median(err) < 0.1e-3) == dithered    # fixed: stuck at the phases the polls see


def test_rejects_bad_settings():
    with pytest.raises(ValueError):
        FrameClock(window=0.0)
