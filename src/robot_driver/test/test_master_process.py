"""
Kill the driver process (SIGKILL) mid-motion.

The simulated drives stop on the lost master heartbeat.

The master runs in a child process over a python-can-remote server on
127.0.0.1; the drives run here on their own remote connections. The stop time
is measured on the drives' clock (their simulated time, which a host stall
slows down) and printed with the wall-clock figure.
"""
import math
from pathlib import Path
import select
import subprocess
import sys
import time

import pytest
from robot_driver.cia402 import State
from sim_plant.sim_drive import EMCY_HEARTBEAT

MASTER = Path(__file__).with_name('master_process.py')
U1, U2 = 0.005, 2 * math.pi


def test_killed_master_drives_stop_on_the_lost_heartbeat(remote_url, make_config, sim_drives,
                                                         child_env):
    cfg = make_config('remote', remote_url)
    drives = sim_drives(cfg).drives
    child = subprocess.Popen([sys.executable, str(MASTER), remote_url, str(U1), str(U2)],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             env=child_env)
    try:
        started = (select.select([child.stdout], [], [], 20)[0]
                   and child.stdout.readline().strip() == 'moving')
        if not started:
            child.kill()
            pytest.fail(f'master process did not start moving: {child.stderr.read()[-3000:]}')
        assert all(d.state is State.OPERATION_ENABLED for d in drives)
        assert (abs(drives[0].velocity - U1) < 0.01 * U1
                and abs(drives[1].velocity - U2) < 0.01 * U2)
        child.kill()
        killed, killed_sim = time.monotonic(), drives[0].time
        while not all(abs(d.velocity) <= 0.01 * u for d, u in zip(drives, (U1, U2))):
            assert time.monotonic() - killed < 2.0, [d.velocity for d in drives]
            time.sleep(0.001)
        stop, stop_sim = time.monotonic() - killed, drives[0].time - killed_sim
        timeout = cfg.insertion.consumer_heartbeat_timeout
        print(f'\nmaster killed: both drives below 1 % of speed after {stop_sim * 1000:.1f} ms of '
              f'drive time ({stop * 1000:.1f} ms wall clock; consumer heartbeat timeout '
              f'{timeout * 1000:.0f} ms, master heartbeat every '
              f'{cfg.bus.master_heartbeat_period * 1000:.0f} ms)')
        # the drives' clock: a host stall of this process slows it down rather than the physics
        assert timeout - cfg.bus.master_heartbeat_period <= stop_sim <= timeout + 0.05
        end = time.monotonic() + 1.0
        while not all(d.state is State.FAULT for d in drives):
            assert time.monotonic() < end
            time.sleep(0.005)
        assert [d.node.sdo[0x603F].raw for d in drives] == [EMCY_HEARTBEAT] * 2
    finally:
        child.kill()
        child.wait()
