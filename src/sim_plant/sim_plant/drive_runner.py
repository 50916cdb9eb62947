"""Advance simulated drives in real time from a thread (standalone use, tests)."""
import threading
import time
from typing import Callable, Optional, Sequence

import numpy as np

from .sim_drive import MAX_SUBSTEP, SimDrive

StepCallback = Callable[[float, Sequence[np.ndarray]], None]


class DriveRunner:
    """
    Calls ``advance(dt)`` of every drive about every ``period`` s with the elapsed time.

    ``dt`` is at most ``max_step``: when the host stalls the process, simulated
    time slows down instead of leaping past heartbeats still queued on the bus.
    ``on_step(dt, velocities)`` gets each drive's substep velocities (SI), the
    same substeps for all drives, so a caller can integrate their motion.
    """

    def __init__(self, drives: Sequence[SimDrive], period: float = MAX_SUBSTEP,
                 max_step: float = 0.005,
                 on_step: Optional[StepCallback] = None):
        self.drives = tuple(drives)
        self.period = period
        self.max_step = max_step
        self.on_step = on_step
        self._lateness = 0.0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name='sim_drive_runner', daemon=True)

    def start(self) -> 'DriveRunner':
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join()

    def step_lateness(self) -> float:
        """
        Return the worst time (s) a step came later than ``period`` since the last call.

        For diagnostics.
        """
        worst, self._lateness = self._lateness, 0.0
        return worst

    def _run(self) -> None:
        last = time.monotonic()
        while not self._stop.wait(self.period):
            now = time.monotonic()
            self._lateness = max(self._lateness, now - last - self.period)
            dt = min(now - last, self.max_step)
            velocities = [d.advance(dt) for d in self.drives]
            if self.on_step is not None:
                self.on_step(dt, velocities)
            last = now
