"""
Joint states out of the drives' feedback TPDOs: one snapshot per SYNC, from a thread of its own.

canopen's receive thread counts each drive's synchronous TPDOs; when every
set-up drive's have come once more (the drives' answers to one SYNC, even when
they interleave with the next SYNC's) it takes a snapshot (stamp, names,
positions, velocities of those drives) into a queue, so that feedback a stall
of the process let pile up still comes out one snapshot per SYNC. A drive
that is not set up (its set-up failed: NMT stopped, no feedback) is left out
of the snapshot rather than stopping it. The thread of this class hands the
snapshots to ``publish`` and calls ``idle()`` at least every 50 ms.
"""
import collections
import functools
import threading
from typing import Callable, Sequence

from .remote_drive import RemoteDrive, SYNC_TPDOS


class JointFeed:
    """Calls ``publish(stamp, names, positions, velocities)`` once per SYNC's feedback."""

    def __init__(self, drives: Sequence[RemoteDrive], publish: Callable, idle: Callable[[], None]):
        self._drives = tuple(drives)
        self._publish = publish
        self._idle = idle
        self._received = {(d.name, n): 0 for d in self._drives for n in SYNC_TPDOS}
        self._complete = 0                  # SYNCs whose feedback every set-up drive delivered
        self._feeding = ()                  # the drives set up, as last seen
        self._base = dict(self._received)   # counts when they were last seen
        self._queue = collections.deque(maxlen=100)
        self._ready = threading.Event()
        self._stop = False
        for d in self._drives:
            for n in SYNC_TPDOS:
                d.node.tpdo[n].add_callback(functools.partial(self._on_tpdo, (d.name, n)))
        self._thread = threading.Thread(target=self._run, name='joint_state_publisher',
                                        daemon=True)
        self._thread.start()

    def _on_tpdo(self, key, _pdo_map) -> None:
        self._received[key] += 1            # canopen's one receive thread: no lock needed
        feeding = tuple(d for d in self._drives if d.configured)
        if feeding != self._feeding:        # counted afresh from here
            self._feeding = feeding
            self._base = dict(self._received)
            self._complete = 0
        counts = [self._received[(d.name, n)] - self._base[(d.name, n)]
                  for d in feeding for n in SYNC_TPDOS]
        if counts and min(counts) > self._complete:
            self._complete += 1
            self._queue.append((max(d.stamp for d in feeding), tuple(d.name for d in feeding),
                                tuple(d.position for d in feeding),
                                tuple(d.velocity for d in feeding)))
            self._ready.set()

    def _run(self) -> None:
        while not self._stop:
            if self._ready.wait(0.05):
                self._ready.clear()
                while self._queue and not self._stop:
                    self._publish(*self._queue.popleft())
            self._idle()

    def stop(self) -> None:
        """End the thread (at once when called from it)."""
        self._stop = True
        self._ready.set()
        if self._thread is not threading.current_thread():
            self._thread.join(1.0)
