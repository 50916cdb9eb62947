"""The python-can-remote cyclic-task workaround: needed, and working, over a real remote server."""
import select
import subprocess
import sys
import time

import can
import canopen
import pytest
from robot_driver.can_bus import open_bus

HEARTBEAT = 0x77F
PERIOD = 0.01


def frames(bus, duration, cob_id=HEARTBEAT):
    """(time, data) of the ``cob_id`` frames received during ``duration``."""
    out, end = [], time.monotonic() + duration
    while time.monotonic() < end:
        msg = bus.recv(0.01)
        if msg is not None and msg.arbitration_id == cob_id:
            out.append((time.monotonic(), bytes(msg.data)))
    return out


def test_without_the_workaround_canopen_cannot_update_a_remote_heartbeat(remote_url):
    bus = can.Bus(interface='remote', channel=remote_url)
    try:
        task = canopen.Network(bus).send_periodic(HEARTBEAT, [0x7F], PERIOD)
        with pytest.raises(TypeError):
            task.update([0x05])       # NmtSlave does this on every NMT state change
    finally:
        bus.shutdown()


def test_with_the_workaround_the_updated_heartbeat_goes_on_the_bus(remote_url):
    tx, rx = (open_bus('remote', remote_url, 1000000),
              can.Bus(interface='remote', channel=remote_url))
    try:
        task = canopen.Network(tx).send_periodic(HEARTBEAT, [0x7F], PERIOD)
        assert {data for _, data in frames(rx, 0.1)} == {b'\x7f'}
        task.update([0x05])
        frames(rx, 0.03)
        late = frames(rx, 0.2)
        assert {data for _, data in late} == {b'\x05'} and len(late) >= 10
        task.stop()
    finally:
        tx.shutdown()
        rx.shutdown()


SENDER = f"""
import sys, time, canopen
from robot_driver.can_bus import open_bus
canopen.Network(open_bus('remote', sys.argv[1], 1000000)).send_periodic(
    {HEARTBEAT}, [0x05], {PERIOD})
print('sending', flush=True)
time.sleep(60)
"""


def test_periodic_frames_end_with_the_killed_sender(remote_url, child_env):
    """They are sent by the client process, not by the server on its behalf."""
    rx = can.Bus(interface='remote', channel=remote_url)
    child = None
    try:
        child = subprocess.Popen([sys.executable, '-c', SENDER, remote_url],
                                 stdout=subprocess.PIPE, text=True,
                                 env=child_env)
        assert (select.select([child.stdout], [], [], 15)[0]
                and child.stdout.readline().strip() == 'sending')
        assert len(frames(rx, 0.1)) >= 5
        child.kill()
        killed = time.monotonic()
        after = [t - killed for t, _ in frames(rx, 0.3)]
        print(f'\n{len(after)} periodic frames after SIGKILL, the last '
              f'{max(after, default=0) * 1000:.1f} ms after')
        assert not after or max(after) < 3 * PERIOD
    finally:
        if child is not None:
            child.kill()
            child.wait()
        rx.shutdown()
