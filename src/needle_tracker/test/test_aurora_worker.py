"""The link process against the emulator: reports, reopening by itself, a crash seen."""
import io
import os
import signal
import threading
import time

from needle_tracker.aurora_link import Coil, Frame, LinkConfig, MISSING, VISIBLE
from needle_tracker.aurora_worker import decode, encode, LENGTH, LinkProcess, WorkerConfig
import numpy as np
import pytest
from sim_plant.aurora_emulator import AuroraFault

TIP = 0x0A
COILS = {TIP: (np.zeros(3), np.array([0.0, 0.0, 1.0]))}


def reports_until(worker, done, timeout=10.0):
    """Read reports until ``done(report)``; return them all."""
    out, end = [], time.monotonic() + timeout
    while time.monotonic() < end:
        out.append(worker.read())
        assert out[-1] is not None, f'the worker ended: {worker.ended()}'
        if done(out[-1]):
            return out
    raise AssertionError(f'no such report within {timeout} s: {out[-3:]}')


def test_a_report_and_its_frame_come_through_the_encoding_whole():
    frame = Frame(12.5, 1.7e9, 0x0100, 4711, {
        TIP: Coil(TIP, VISIBLE, np.array([0.01, -0.02, 0.3]), np.array([0.0, 0.6, 0.8]), 2e-4,
                  0x31, 4711),
        0x0B: Coil(0x0B, MISSING, np.full(3, np.nan), np.full(3, np.nan), np.nan, 0x21, None)})
    data = encode(('frame', frame, 3, 0.004))
    assert LENGTH.unpack(data[:LENGTH.size])[0] == len(data) - LENGTH.size
    kind, back, repeats, reply_time = decode(data[LENGTH.size:])
    assert (kind, repeats, reply_time) == ('frame', 3, 0.004)
    assert (back.receive_monotonic, back.receive_wall, back.system_status, back.frame_number) \
        == (12.5, 1.7e9, 0x0100, 4711)
    for handle, coil in frame.coils.items():
        got = back.coils[handle]
        assert isinstance(got.position, np.ndarray) and isinstance(got.axis, np.ndarray)
        np.testing.assert_array_equal(got.position, coil.position)
        np.testing.assert_array_equal(got.axis, coil.axis)
        assert (got.handle, got.state, got.port_status, got.frame_number) == \
            (coil.handle, coil.state, coil.port_status, coil.frame_number)
    assert decode(encode(('failed', 'DeviceGone', 'gone'))[LENGTH.size:]) == \
        ('failed', 'DeviceGone', 'gone')


def test_the_worker_runs_as_its_caller_and_the_spare_starts_at_default_scheduling():
    """A spare's Python start never runs at the node's real-time priority."""
    worker = LinkProcess(WorkerConfig(LinkConfig('/nonexistent/aurora', (TIP,)),
                                      poll_period=0.002, reconnect_period=0.3))
    errors = []

    def start_real_time():
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))
        except PermissionError:
            errors.append('SCHED_FIFO not allowed here')
            return
        worker.start()
    thread = threading.Thread(target=start_real_time)
    thread.start()
    thread.join()
    if errors:
        pytest.skip(errors[0])
    try:
        assert os.sched_getscheduler(worker.proc.pid) == os.SCHED_FIFO
        assert os.sched_getparam(worker.proc.pid).sched_priority == 10
        assert os.sched_getscheduler(worker.spare.pid) == os.SCHED_OTHER
    finally:
        worker.stop()


def test_a_report_cut_short_reads_as_the_end_of_the_worker():
    class Cut:
        stdout = io.BytesIO(encode(('repeated', 7, 2)) + encode(('bad_reply', 'crc'))[:-3])
    worker = LinkProcess(None)
    worker.proc = Cut
    assert worker.read() == ('repeated', 7, 2)
    assert worker.read() is None


def test_the_link_process_reports_reopens_and_its_crash_is_seen(fed_aurora):
    aurora = fed_aurora(COILS)
    worker = LinkProcess(WorkerConfig(LinkConfig(str(aurora.pty.link_path), (TIP,)),
                                      poll_period=0.002, reconnect_period=0.3))
    worker.start()
    try:
        first = reports_until(worker, lambda r: r[0] == 'connected')[-1][1]
        frames = reports_until(worker, lambda r: r[0] == 'frame' and r[1].frame_number > 40)
        frames = [r for r in frames if r[0] == 'frame']
        numbers = [r[1].frame_number for r in frames]
        assert numbers[0] > first.frame_number and np.all(np.diff(numbers) > 0)
        assert sum(r[2] for r in frames) > len(frames)          # 2 ms polls, 25 ms frames
        assert all(r[1].coils[TIP].visible for r in frames)

        aurora.pty.close_link()
        failed = reports_until(worker, lambda r: r[0] == 'failed')[-1]
        # ndicapi takes the empty read of a hung-up pty for a timeout, an EIO for a failure
        assert failed[1] in ('DeviceGone', 'LinkTimeout') and 'link lost' in failed[2]
        aurora.pty.reopen_link()
        reports_until(worker, lambda r: r[0] == 'connected')
        reports_until(worker, lambda r: r[0] == 'frame')

        os.kill(worker.pid, signal.SIGSEGV)     # as ndicapy crashes on some corrupted replies
        end = time.monotonic() + 5.0
        while worker.read() is not None:
            assert time.monotonic() < end
        assert worker.ended() == 'killed by SIGSEGV'
    finally:
        worker.stop()


def test_bad_crcs_drop_replies_and_reopen_the_link_only_when_they_last(fed_aurora):
    aurora = fed_aurora(COILS)
    worker = LinkProcess(WorkerConfig(LinkConfig(str(aurora.pty.link_path), (TIP,)),
                                      poll_period=0.002, reconnect_period=0.3,
                                      crc_errors_for=1.0))
    worker.start()
    try:
        reports_until(worker, lambda r: r[0] == 'frame')
        aurora.pty.inject(AuroraFault('crc_errors', 0.5, fraction=1.0))
        spell = reports_until(worker, lambda r: r[0] == 'frame' and r[1].coils[TIP].visible)
        kinds = {r[0] for r in spell}
        assert 'bad_reply' in kinds and 'failed' not in kinds and 'opening' not in kinds
        aurora.pty.inject(AuroraFault('crc_errors', 2.0, fraction=1.0))
        failed = reports_until(worker, lambda r: r[0] == 'failed')[-1]
        assert failed[1] == 'CrcError' and 'bad CRCs only for 1 s' in failed[2]
        reports_until(worker, lambda r: r[0] == 'connected', timeout=15.0)
    finally:
        worker.stop()
