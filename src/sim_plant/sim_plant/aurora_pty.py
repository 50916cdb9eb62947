"""
An :class:`~aurora_emulator.AuroraEmulator` served as a serial device on a pty.

Use::

    link = AuroraPty(emulator, link_path='/tmp/aurora')    # opens the pty and serves it
    link.path                 # the device (/dev/pts/N); link_path, when given, points at it
    link.inject(AuroraFault('link_closed', duration=1.0))   # other kinds go to the emulator
    link.close_link(); link.reopen_link()
    link.stop()               # or use it as a context manager

The pty recipe of ../shared/ndi-aurora.md: ``os.openpty()``, the slave set
raw and kept open (else the master reads EIO whenever the host has it
closed); the host opens the slave's path. A thread reads the master, cuts the byte stream at CR
(LF dropped: commands are text) and answers each command at once with
``emulator.respond(command, clock())``, ``emulator.reply_delay`` seconds late
under slow_replies. The host's baud settings reach nothing, as on any pty.

``close_link()`` makes the device vanish: master and slave closed (the host's
reads and writes fail with EIO), the symlink removed. ``reopen_link()`` makes
a new pty and points the symlink at it; the host must open the path again.
The emulator keeps its state across, as a unit whose cable was pulled does.
"""
import os
import queue
import select
import threading
import time
import tty
from typing import Callable, Optional

from .aurora_emulator import AuroraEmulator, AuroraFault


class AuroraPty:
    """Serves ``emulator`` on a pty in a thread of its own, from construction to :meth:`stop`."""

    def __init__(self, emulator: AuroraEmulator, link_path: str = '',
                 clock: Callable[[], float] = time.time):
        """``link_path``: a symlink kept pointing at the pty ('' none); ``clock``: now [s]."""
        if link_path and os.path.lexists(link_path) and not os.path.islink(link_path):
            raise FileExistsError(f'{link_path} exists and is not a symlink')
        self.emulator = emulator
        self.link_path = link_path
        self.clock = clock
        self.path: Optional[str] = None
        self._master = self._slave = None
        self._reopen_at = None                  # time.monotonic() of a link_closed's end
        self._requests = queue.SimpleQueue()
        self._wake_read, self._wake_write = os.pipe()
        self._stopping = threading.Event()
        self._open()
        self._thread = threading.Thread(target=self._serve, name='aurora_pty', daemon=True)
        self._thread.start()

    def __enter__(self):
        """Serve until the block ends."""
        return self

    def __exit__(self, *exc):
        """Stop serving."""
        self.stop()

    def close_link(self):
        """Make the device vanish: pty closed, symlink removed."""
        self._call(self._close)

    def reopen_link(self):
        """Serve a new pty (closing the present one), the symlink pointed at it."""
        self._call(self._reopen)

    def inject(self, fault: AuroraFault):
        """Start ``fault`` now: link_closed closes the link for its duration, others the unit's."""
        if fault.kind != 'link_closed':
            self.emulator.inject(fault, self.clock())
            return

        def close_for_a_while():
            self._close()
            self._reopen_at = time.monotonic() + fault.duration
        self._call(close_for_a_while)

    def stop(self):
        """Stop the thread and close the link; idempotent."""
        if self._thread.is_alive():
            self._stopping.set()
            self._call(None)
            self._thread.join()
            os.close(self._wake_read)
            os.close(self._wake_write)

    # ---- the serving thread's side

    def _call(self, action):
        """Run ``action`` on the serving thread (None: end it) and wait until it ran."""
        done = threading.Event()
        self._requests.put((action, done))
        os.write(self._wake_write, b'.')
        done.wait()

    def _open(self):
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        self.path = os.ttyname(self._slave)
        if self.link_path:
            temporary = f'{self.link_path}.{os.getpid()}.tmp'
            os.symlink(self.path, temporary)
            os.replace(temporary, self.link_path)      # atomic: the path is never missing

    def _close(self):
        self._reopen_at = None
        if self._master is None:
            return
        if self.link_path and os.path.islink(self.link_path) and \
                os.readlink(self.link_path) == self.path:
            os.unlink(self.link_path)
        os.close(self._master)
        os.close(self._slave)
        self._master = self._slave = self.path = None

    def _reopen(self):
        self._close()
        self._open()

    def _serve(self):
        pending = b''
        while True:
            wait = None if self._reopen_at is None else max(0.0,
                                                            self._reopen_at - time.monotonic())
            watched = [self._wake_read] + ([self._master] if self._master is not None else [])
            ready, _, _ = select.select(watched, [], [], wait)
            if self._reopen_at is not None and time.monotonic() >= self._reopen_at:
                self._reopen()
                pending = b''
                continue
            if self._wake_read in ready:
                os.read(self._wake_read, 256)
                while not self._requests.empty():
                    action, done = self._requests.get()
                    if action is None:
                        self._close()
                        done.set()
                        return
                    action()
                    done.set()
                pending = b''
                continue
            try:
                data = os.read(self._master, 4096)
            except OSError:         # EIO: the far side is not there; look again shortly
                self._stopping.wait(0.01)
                continue
            pending += data.replace(b'\n', b'')
            while b'\r' in pending:
                command, pending = pending.split(b'\r', 1)
                self._answer(command)

    def _answer(self, command: bytes):
        now = self.clock()
        reply = self.emulator.respond(command, now)
        if reply is None:
            return
        delay = self.emulator.reply_delay(now)
        if delay > 0 and self._stopping.wait(delay):
            return
        while reply:
            try:
                reply = reply[os.write(self._master, reply):]
            except OSError:         # the far side went away: the reply is lost, as on a wire
                return
