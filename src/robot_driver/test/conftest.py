"""
Fixtures of the robot_driver tests.

Configurations on private buses, a python-can-remote server, a master with simulated drives.

Every bus is real python-can: ``virtual`` with a channel of its own per test
in-process, a python-can-remote server bound to 127.0.0.1 on a free port
across processes. Master and drives talk only through the bus.
"""
import os
import sys
import time
import uuid

from needle_common.param_files import merge
import pytest
from robot_driver import bus_config
from robot_driver.can_bus import open_bus
from robot_driver.drive_master import DriveMaster
from sim_plant.can_server import server_process
from sim_plant.drive_runner import DriveRunner
from sim_plant.sim_drive import SimDrive


def _make_config(interface: str, channel: str, **overrides) -> bus_config.DriverConfig:
    return bus_config.load(merge({'bus': {'interface': interface, 'channel': channel}},
                                 overrides))


class SimDrives:
    """Simulated insertion and rotation drives on the configured bus, advanced in real time."""

    def __init__(self, cfg: bus_config.DriverConfig, lag: float = 0.002):
        self.drives = [SimDrive(open_bus(cfg.bus.interface, cfg.bus.channel, cfg.bus.bitrate),
                                d.node_id,
                                d.scaling, lag) for d in cfg.drives]
        self.runner = DriveRunner(self.drives).start()

    def close(self) -> None:
        self.runner.stop()
        for d in self.drives:
            d.close()


@pytest.fixture
def make_config():
    """
    Provide a factory of the default parameters on a bus.

    ``make_config(interface, channel, **nested_overrides)``.
    """
    return _make_config


@pytest.fixture
def child_env() -> dict:
    """Environment for a child Python that imports what this one does."""
    return dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))


@pytest.fixture
def sim_drives():
    """
    Provide a factory of started SimDrives, stopped afterwards.

    ``sim_drives(cfg)``.
    """
    started = []

    def start(cfg: bus_config.DriverConfig) -> SimDrives:
        started.append(SimDrives(cfg))
        return started[-1]
    yield start
    for s in started:
        s.close()


#: A loaded 2-core host can starve one thread for 100 ms and more: the master judges
#: the drives' heartbeats (50 ms) after 6 periods, not 3, where a test is not about them.
TOLERANT = {'bus': {'heartbeat_multiplier': 6.0}}


class Rig:
    """Master and two simulated drives on a virtual bus of their own."""

    def __init__(self, lag: float = 0.002, **overrides):
        self.cfg = _make_config('virtual', 'rig-' + uuid.uuid4().hex,
                                **merge(TOLERANT, overrides))
        self.lag = lag
        self.sim = SimDrives(self.cfg, lag)
        self.drives = self.sim.drives
        self.master = DriveMaster(self.cfg)
        self.master.open()

    def close(self) -> None:
        self.master.close()
        self.sim.close()

    def hold(self, u1: float, u2: float, duration: float, period: float = 0.01):
        """Command (u1, u2) at 100 Hz for ``duration``; the last command's result."""
        end = time.monotonic() + duration
        while True:
            result = self.master.command(u1, u2)
            if time.monotonic() >= end:
                return result
            time.sleep(period)

    def command_until(self, u1: float, u2: float, accept, timeout: float = 2.0):
        """
        Command (u1, u2) until ``accept(result)``.

        Return that result (a host stall may trip the watchdog).
        """
        end = time.monotonic() + timeout
        while not accept(result := self.master.command(u1, u2)):
            assert time.monotonic() < end, f'timed out commanding ({u1}, {u2}): {result}'
            time.sleep(0.002)
        return result

    def reach(self, u1: float, u2: float, timeout: float = 2.0):
        """Command (u1, u2) until both are reported within 1 %."""
        def there():
            return all(abs(v - u) <= 0.01 * abs(u)
                       for v, u in zip(self.master.joint_state().velocity, (u1, u2)))
        self.wait_for(there, timeout, f'speed ({u1}, {u2})', command=(u1, u2))

    def wait_for(self, predicate, timeout: float = 2.0, what: str = 'condition', command=None):
        """Poll ``predicate()``, commanding ``command`` (u1, u2) meanwhile if given."""
        end = time.monotonic() + timeout
        while not predicate():
            assert time.monotonic() < end, \
                f'timed out waiting for {what}: {self.master.joint_state()}'
            if command is not None:
                self.master.command(*command)
            time.sleep(0.002)


@pytest.fixture
def rig_factory():
    rigs = []

    def make(**kwargs) -> Rig:
        rigs.append(Rig(**kwargs))
        return rigs[-1]
    yield make
    for r in rigs:
        r.close()


@pytest.fixture
def rig(rig_factory) -> Rig:
    """Provide an enabled rig with the default configuration."""
    r = rig_factory()
    r.master.enable()
    return r


@pytest.fixture
def remote_url():
    """URL of a python-can-remote server (virtual bus, 127.0.0.1, free port), killed afterwards."""
    with server_process('remote-' + uuid.uuid4().hex) as url:
        yield url
