"""
The link over ndicapy and a real pty, against the wire-level Aurora emulator.

Frames decoded (positions and axes against the field generator's truth), stamps
against the emulator's true measurement times, TX-only and BX-only units, the
device vanishing and coming back, and the faults a unit shows.
"""
import random
import time

from needle_tracker import aurora_link as al
from needle_tracker import tracker_status as ts
from needle_tracker.frame_clock import FrameClock, poll_wait
import numpy as np
import pytest
from sim_plant.aurora_emulator import AuroraFault

TIP, TARGET = 0x0A, 0x0B
COILS = {TIP: (np.zeros(3), np.array([0.0, 0.0, 1.0])),
         TARGET: (np.array([0.01, -0.015, 0.09]), np.array([0.0, 0.6, 0.8]))}
POLL = 0.002


def open_link(aurora, reply_format):
    """Return the link, open, and the frame number of its opening poll (no new frame)."""
    link = al.AuroraLink(al.LinkConfig(str(aurora.pty.link_path), (TIP, TARGET),
                                       reply_format=reply_format))
    return link, link.open().frame_number


class Polled(list):
    """
    New frames as [(frame, stamp [s, wall clock])].

    ``stalled``: the fraction of polls that came over 10 ms late (the host,
    busy, did not run the poller).
    """

    stalled = 0.0


def new_frames(link, seconds, clock=None, last=None) -> Polled:
    """
    Poll every POLL s on average for ``seconds``; return the new frames.

    ``last``: the frame number seen last (a repeat of it is no new frame).
    """
    clock, rng = clock or FrameClock(), random.Random(1)
    out, late, polls = Polled(), 0, 0
    due, end = time.monotonic(), time.monotonic() + seconds
    while time.monotonic() < end:
        start = time.monotonic()
        late, polls = late + (start - due > 0.01), polls + 1
        frame = link.poll()
        if frame.frame_number != last:
            last = frame.frame_number
            out.append((frame, frame.wall(clock.stamp(last, frame.receive_monotonic))))
        due = start + poll_wait(POLL, rng)
        time.sleep(max(0.0, due - time.monotonic()))
    out.stalled = late / polls
    return out


def judge(err, stalled, what):
    """
    Assert the p99 of stamp errors ``err`` [s] is at most 1 ms.

    Unless the host stalled the poller: then skip, naming the figures (the
    clock cannot see past a starved poller).
    """
    p99 = np.percentile(np.abs(err), 99)
    text = (f'{what}: {len(err)} frames, stamp error p99 {p99 * 1e3:.3f} ms, median '
            f'{np.median(err) * 1e3:+.3f} ms, max {np.abs(err).max() * 1e3:.3f} ms; '
            f'{stalled:.1%} of the polls stalled')
    print(text)
    if stalled > 0.01:
        pytest.skip(f'the host stalled the poller: stamps not judged ({text})')
    assert p99 <= 1e-3, text


def in_aurora(aurora, handle):
    """Return the true position [m] and axis of a coil in aurora."""
    p, axis = aurora.coils[handle]
    r = aurora.field.rotation
    return r.T @ (p - aurora.field.position), r.T @ axis


@pytest.mark.parametrize('reply_format', ['tx', 'bx'])
def test_frames_decoded_and_stamped_by_a_unit_offering_one_format(fed_aurora, reply_format):
    aurora = fed_aurora(COILS, reply_formats=(reply_format.upper(),))
    link, opening = open_link(aurora, reply_format)
    frames = new_frames(link, 7.0, last=opening)
    link.close()
    numbers = [f.frame_number for f, _ in frames]
    assert len(frames) > 0.5 * 7.0 / 0.025 and np.all(np.diff(numbers) > 0)   # a busy host
    assert 2 in np.diff(numbers)                        # a number skipped is not a lost frame
    for handle in (TIP, TARGET):
        coils = [f.coils[handle] for f, _ in frames]
        assert all(c.visible for c in coils) and all(c.port_status & ts.ENABLED for c in coils)
        p, axis = in_aurora(aurora, handle)
        positions = np.array([c.position for c in coils])
        assert np.linalg.norm(positions.mean(axis=0) - p) < 0.05e-3
        assert np.abs(positions - p).max() < 0.6e-3    # 0.1 mm noise, 0.01 mm steps
        assert np.allclose([c.axis for c in coils], axis, atol=1e-3)
        assert np.allclose([c.rms_error for c in coils], 0.2e-3, atol=1e-6)
    other = 'bx' if reply_format == 'tx' else 'tx'
    with pytest.raises(al.SetupError, match=f'does the unit offer {other.upper()} replies'):
        open_link(aurora, other)
    err = aurora.errors(numbers, [s for _, s in frames])[40:]       # after the first second
    judge(err, frames.stalled, reply_format.upper())


def test_the_device_vanishes_and_comes_back(fed_aurora):
    aurora = fed_aurora(COILS)
    link, opening = open_link(aurora, 'tx')
    clock = FrameClock()
    before = new_frames(link, 3.0, clock, opening)     # a mature window: its period is kept
    aurora.pty.close_link()
    with pytest.raises((al.DeviceGone, al.LinkTimeout)):    # EIO, or the empty read of a
        for _ in range(10):                                 # hung-up pty (ndicapi: timeout)
            link.poll()
    assert not link.is_open
    with pytest.raises(al.DeviceGone, match='cannot open'):
        link.open()
    aurora.pty.reopen_link()
    opening = link.open().frame_number
    clock.reset()
    after = new_frames(link, 2.0, clock, opening)
    link.close()
    assert after[0][0].frame_number < 20 < before[-1][0].frame_number   # TSTART:80: from 0
    assert all(f.coils[TIP].visible for f, _ in after)
    frames = before + after
    err = aurora.errors([f.frame_number for f, _ in frames], [s for _, s in frames])
    first = np.abs(err[len(before):]).max()
    stalled = max(before.stalled, after.stalled)
    print(f'after the reopening: max stamp error {first * 1e3:.3f} ms from the first frame')
    assert first < 5e-3 or stalled > 0.01               # early: up to the least delay so far
    judge(err[len(before) + 40:], stalled, 'after the reopening, from 1 s on')


def states_during(link, aurora, fault, handle=TIP):
    """Inject ``fault`` and poll through it; return the coil states seen and the frames."""
    aurora.pty.inject(fault)
    frames = [f for f, _ in new_frames(link, fault.duration + 0.1)]
    return {f.coils[handle].state for f in frames}, frames


@pytest.mark.parametrize('reply_format', ['tx', 'bx'])
def test_faults_of_the_unit(fed_aurora, reply_format):
    aurora = fed_aurora(COILS)
    link, _ = open_link(aurora, reply_format)

    seen, frames = states_during(link, aurora, AuroraFault('out_of_volume', 0.3, (TIP,)))
    assert 'out of volume' in seen and all(f.coils[TARGET].visible for f in frames)
    out = [f.coils[TIP] for f in frames if not f.coils[TIP].visible]
    assert all(np.isnan(c.position).all() and c.port_status & ts.OUT_OF_VOLUME for c in out)

    seen, frames = states_during(link, aurora, AuroraFault('partly_out_of_volume', 0.3, (TIP,)))
    assert 'partly out of volume' in seen
    part = [f.coils[TIP] for f in frames if not f.coils[TIP].visible]
    assert all(c.port_status & 0xFF == ts.OCCUPIED | ts.INITIALISED | ts.ENABLED
               | ts.PARTLY_OUT_OF_VOLUME for c in part)            # BX: no sign extension left

    seen, _ = states_during(link, aurora, AuroraFault('coil_missing', 0.3, (TIP,)))
    assert al.MISSING in seen and al.VISIBLE in seen

    seen, frames = states_during(link, aurora, AuroraFault('field_generator', 0.3))
    lost = [f for f in frames if f.system_status & ts.FIELD_GENERATOR_DISCONNECTED]
    assert lost and all(not c.visible for f in lost for c in f.coils.values())

    aurora.pty.inject(AuroraFault('repeated_frames', 1.0))
    injected = time.monotonic()
    polls = []
    while time.monotonic() - injected < 0.5:            # twenty frame periods
        polls.append(link.poll().frame_number)
        time.sleep(0.01)
    assert len(polls) > 5 and polls == [polls[0]] * len(polls)   # one number: no new frame
    time.sleep(0.5)

    aurora.pty.inject(AuroraFault('crc_errors', 0.3, fraction=1.0))
    with pytest.raises(al.CrcError):
        link.poll()
    assert link.is_open                                 # the reply was read to its end
    time.sleep(0.3)
    assert link.poll().coils[TIP].visible
    link.close()


def test_a_silent_unit_times_out(fed_aurora):
    aurora = fed_aurora(COILS)
    link, _ = open_link(aurora, 'tx')
    aurora.pty.inject(AuroraFault('silent', 6.0))
    start = time.monotonic()
    with pytest.raises(al.LinkTimeout):
        link.poll()
    assert 4.0 < time.monotonic() - start < 7.0 and not link.is_open


def test_a_unit_that_does_not_answer_init_gets_a_break_and_init_again(fed_aurora):
    aurora = fed_aurora(COILS)
    aurora.pty.inject(AuroraFault('silent', 3.0))       # INIT times out (5 s); a pty carries
    start = time.monotonic()                            # no break: its reply times out too
    link, _ = open_link(aurora, 'tx')
    assert 9.0 < time.monotonic() - start < 12.0 and link.poll().coils[TIP].visible
    link.close()
