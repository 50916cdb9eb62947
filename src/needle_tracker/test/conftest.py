"""An emulated Aurora on a pty, fed frames ahead of time; a DDS domain and a test node."""
import itertools
import os
import threading
import time

from needle_experiments.background_node import BackgroundNode
import numpy as np
import pytest
from sim_plant.aurora_emulator import AuroraEmulator
from sim_plant.aurora_frame import FieldGenerator
from sim_plant.aurora_pty import AuroraPty

TIP, TARGET = 0x0A, 0x0B
PERIOD = 0.025                              # s, the emulated frame period


class FedAurora:
    """
    An AuroraEmulator on a pty at ``path`` (a symlink), fed 40 Hz frames of still coils.

    Frame n is measured at ``t0 + PERIOD n`` (wall clock, the pty's clock); the
    counter skips a number now and then (a frame not fed). ``coils``: handle ->
    (position [m], axis) in needle_base; each reading has Gaussian noise
    ``noise`` [m] and the FieldGenerator's random roll. The emulator makes
    TSTART:80's frame number 0, so a reported number m is frame m + base of its
    connection: :meth:`errors` finds the base.
    """

    def __init__(self, path, coils, reply_formats=('TX', 'BX'), noise=0.1e-3, seed=1):
        self.emulator = AuroraEmulator(tuple(coils), reply_formats, seed)
        self.field = FieldGenerator(seed=seed)
        self.coils, self.noise = coils, noise
        self.rng = np.random.default_rng(seed)
        self.t0 = time.time() + 0.05
        self.stopping = threading.Event()
        self.feeder = threading.Thread(target=self.feed, daemon=True)
        self.feeder.start()
        self.pty = AuroraPty(self.emulator, link_path=str(path))

    def feed(self):
        """Keep about a second of frames queued ahead of their measurement times."""
        n = 0
        while not self.stopping.is_set():
            while self.t0 + PERIOD * n < time.time() + 1.0:
                readings = {
                    h: self.field.reading(p + self.rng.normal(scale=self.noise, size=3), axis,
                                          True, 0.2e-3)
                    for h, (p, axis) in self.coils.items()}
                self.emulator.set_frame(n, self.t0 + PERIOD * n, readings)
                n += 2 if self.rng.random() < 0.05 else 1
            self.stopping.wait(0.2)

    def errors(self, numbers, stamps):
        """
        Return the stamp errors [s] of frames (reported numbers, stamps [s, wall clock]).

        The numbers restart with each connection; each run of increasing numbers
        gets the base that puts most of its stamps nearest their frame's time.
        """
        numbers, stamps = np.asarray(numbers), np.asarray(stamps, dtype=float)
        cuts = np.flatnonzero(np.diff(numbers) <= 0) + 1
        out = []
        for m, s in zip(np.split(numbers, cuts), np.split(stamps, cuts)):
            base = np.median(np.round((s - self.t0) / PERIOD - m))
            out.append(s - (self.t0 + PERIOD * (m + base)))
        return np.concatenate(out)

    def close(self):
        self.stopping.set()
        self.feeder.join()
        self.pty.stop()


@pytest.fixture
def fed_aurora(tmp_path):
    """Return a factory of :class:`FedAurora` on ``tmp_path/aurora*``; all closed at teardown."""
    made = []

    def start(coils, **kwargs):
        made.append(FedAurora(tmp_path / f'aurora{len(made)}', coils, **kwargs))
        return made[-1]
    yield start
    for aurora in made:
        aurora.close()


_domains = itertools.count()


@pytest.fixture
def domain_id():
    """Return a ROS_DOMAIN_ID for this test alone (1..200; spread by PID across runs)."""
    return 1 + (os.getpid() * 7 + next(_domains)) % 200


@pytest.fixture
def test_node(domain_id):
    """Return a spinning rclpy node (``.node``) on this test's domain."""
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    n = BackgroundNode('tracker_test_probe', domain_id)
    yield n
    n.close()
