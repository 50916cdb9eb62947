"""
The Aurora link in a process of its own: polling, reopening, new frames only.

ndicapy 3.7.6 crashes its process (it releases a NULL reply) when a reply
fails its CRC and is not valid UTF-8 up to its first NUL byte, as line noise
can make one, TX or BX alike. So the node runs the link in a child process
and starts a new one when it dies: a crash is then one more link failure.

:func:`serve` opens the link, polls every ``poll_period`` on average
(dithered: ``frame_clock.poll_wait``), reports each new frame (its frame
number changed) with the count of polls that repeated the one before, and
after a failure reports it and reopens every ``reconnect_period``. Reports:
``('opening',)`` before each connect sequence, ``('connected', frame)`` with
the opening poll's frame (no new frame), ``('frame', frame, repeats,
reply_time)`` with the time [s] from sending the poll to its reply,
``('repeated', frame_number, repeats)`` when only repeats came for
``KEEPALIVE`` s, ``('bad_reply', text)`` for a reply with a bad CRC (the link
stays open until bad CRCs alone came for ``crc_errors_for`` s), ``('failed',
kind, text)`` with ``kind`` the name of the LinkError subclass. A reader that
hears nothing for long knows the exchange hangs (ndicapi waits 5 s for a
reply) and may kill the process. Receive times are time.monotonic(), one
clock for every process of the host.

``python -m needle_tracker.aurora_worker`` serves with the WorkerConfig
pickled on its stdin, the reports on its stdout, until its stdin closes;
:class:`LinkProcess` is the parent's side. A report goes as marshal bytes
after their length (4 bytes, little endian), a Frame as its plain tuples:
marshal takes a twentieth of pickle's time on a report, and it lies between
reading a reply and publishing its sample; both ends are one interpreter.
"""
from dataclasses import dataclass
import marshal
import os
import pickle
import random
import signal
import struct
import subprocess
import sys
import threading
import time
from typing import Optional

from .aurora_link import AuroraLink, CrcError, Frame, LinkConfig, LinkError
from .frame_clock import poll_wait

#: Longest the worker stays quiet while polls are answered (with repeated frames) [s].
KEEPALIVE = 0.1
#: The reports that carry a Frame (second), and a report's length prefix.
WITH_FRAME = ('connected', 'frame')
LENGTH = struct.Struct('<I')


def encode(report) -> bytes:
    """Return a report as its length and marshal bytes (a Frame as :meth:`Frame.plain`)."""
    if report[0] in WITH_FRAME:
        report = (report[0], report[1].plain(), *report[2:])
    payload = marshal.dumps(report)
    return LENGTH.pack(len(payload)) + payload


def decode(payload: bytes):
    """Return the report of marshal bytes :func:`encode` made."""
    report = marshal.loads(payload)
    if report[0] in WITH_FRAME:
        report = (report[0], Frame.from_plain(report[1]), *report[2:])
    return report


@dataclass(frozen=True)
class WorkerConfig:
    """
    What the worker serves, and how.

    The link, the mean poll period [s], the reopening period [s], and how long
    [s] bad CRCs alone may come before the link is reopened.
    """

    link: LinkConfig
    poll_period: float
    reconnect_period: float
    crc_errors_for: float = 2.0


def serve(config: WorkerConfig, report, stopped: threading.Event, link=None) -> None:
    """Poll and reopen ``link`` (default: an AuroraLink of ``config``) until ``stopped``."""
    link = link or AuroraLink(config.link)
    rng = random.Random()
    last, repeats, next_open = None, 0, time.monotonic()
    reported = next_open
    while not stopped.is_set():
        if not link.is_open:
            if stopped.wait(max(0.0, next_open - time.monotonic())):
                break
            next_open = time.monotonic() + config.reconnect_period
            report(('opening',))
            try:
                first = link.open()
            except LinkError as exc:
                report(('failed', type(exc).__name__,
                        f'cannot connect to {config.link.device}: {exc}'))
                continue
            last, repeats, good = first.frame_number, 0, first.receive_monotonic
            report(('connected', first))
            continue
        start = time.monotonic()
        try:
            frame = link.poll(seen=last)
        except CrcError as exc:
            if start - good < config.crc_errors_for:
                report(('bad_reply', f'{exc}'))
                continue
            link.close()
            report(('failed', type(exc).__name__,
                    f'link lost: bad CRCs only for {config.crc_errors_for:g} s: {exc}'))
            next_open = time.monotonic() + config.reconnect_period
            continue
        except LinkError as exc:
            report(('failed', type(exc).__name__, f'link lost: {exc}'))
            next_open = time.monotonic() + config.reconnect_period
            continue
        good = frame.receive_monotonic
        if frame.frame_number is None or frame.frame_number == last:
            repeats += 1
            if frame.receive_monotonic - reported > KEEPALIVE:
                report(('repeated', frame.frame_number, repeats))
                reported = frame.receive_monotonic
        else:
            report(('frame', frame, repeats, frame.receive_monotonic - start))
            last, repeats, reported = frame.frame_number, 0, frame.receive_monotonic
        stopped.wait(max(0.0, start + poll_wait(config.poll_period, rng) - time.monotonic()))
    link.close()


class LinkProcess:
    """
    The parent's side of the worker: start it, read its reports, stop it.

    A spare process, its modules imported, waits for the next :meth:`start`,
    so that a worker killed or crashed is replaced without the seconds a
    Python start takes on a busy host. The spare starts at the default
    scheduling, so that this start never runs at the real-time priority the
    node may hold (above the driver's); :meth:`start` gives the worker the
    scheduling of the thread that calls it.
    """

    def __init__(self, config: WorkerConfig):
        """Nothing runs until :meth:`start`."""
        self.config = config
        self.proc: Optional[subprocess.Popen] = None
        self.spare: Optional[subprocess.Popen] = None

    @property
    def pid(self) -> Optional[int]:
        """Return the worker's process id (None before the first start)."""
        return self.proc.pid if self.proc else None

    def start(self) -> None:
        """Hand the configuration to the spare (or a new process), and start the next spare."""
        self.proc = self.spare if self.spare is not None else self._spawn()
        _schedule_as_caller(self.proc.pid)
        pickle.dump(self.config, self.proc.stdin)
        self.proc.stdin.flush()
        self.spare = self._spawn()

    @staticmethod
    def _spawn() -> subprocess.Popen:
        """Start a worker process that waits for its configuration, at default scheduling."""
        spawned = []

        def spawn():                # a thread's scheduling is what a process it forks inherits
            try:
                os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
            except OSError:
                pass                # not real time, or not allowed: as the caller
            try:
                spawned.append(subprocess.Popen([sys.executable, '-m', __name__],
                                                stdin=subprocess.PIPE, stdout=subprocess.PIPE))
            except OSError as exc:
                spawned.append(exc)
        thread = threading.Thread(target=spawn, name='link_spawn')
        thread.start()
        thread.join()
        if isinstance(spawned[0], OSError):
            raise spawned[0]
        return spawned[0]

    def read(self):
        """Return the next report, or None once the worker has ended."""
        head = self.proc.stdout.read(LENGTH.size)
        if len(head) < LENGTH.size:
            return None
        payload = self.proc.stdout.read(LENGTH.unpack(head)[0])
        try:
            return decode(payload)
        except (EOFError, ValueError, TypeError):       # cut short: the worker died writing
            return None

    def ended(self) -> str:
        """Wait for the worker to end; return how it did."""
        code = self.proc.wait()
        if code < 0:
            return f'killed by {signal.Signals(-code).name}'
        return f'exit code {code}'

    def kill(self) -> None:
        """Kill the worker at once (a hung exchange); :meth:`read` then returns None."""
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()

    def stop(self, timeout: float = 7.0) -> None:
        """End the worker (stdin closed; killed after ``timeout`` s) and the spare; idempotent."""
        if self.spare is not None:
            self.spare.kill()
            self.spare.wait()
            self.spare = None
        if self.proc is None or self.proc.poll() is not None:
            return
        self.proc.stdin.close()
        try:
            self.proc.wait(timeout)         # at most one ndicapi timeout (5 s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


def _schedule_as_caller(pid: int) -> None:
    """Give process ``pid`` (one thread yet) the calling thread's real-time scheduling, if any."""
    policy = os.sched_getscheduler(0)
    if policy in (os.SCHED_FIFO, os.SCHED_RR):
        try:
            os.sched_setscheduler(pid, policy, os.sched_getparam(0))
        except OSError:
            pass                    # the node was allowed it, the child is not: as it is


def main() -> None:
    """Serve the WorkerConfig pickled on stdin, reports on stdout (:func:`encode`), to EOF."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)    # the parent ends it by closing stdin
    import ndicapy  # noqa: F401 - imported before the configuration comes, for a spare
    try:
        config = pickle.load(sys.stdin.buffer)
    except EOFError:
        return                                      # a spare never used
    out, sys.stdout = sys.stdout.buffer, sys.stderr
    stopped = threading.Event()

    def watch_stdin():
        sys.stdin.buffer.read()
        stopped.set()
    threading.Thread(target=watch_stdin, daemon=True).start()

    def report(message):
        try:
            out.write(encode(message))
            out.flush()
        except BrokenPipeError:
            stopped.set()
    serve(config, report, stopped)


if __name__ == '__main__':
    main()
