"""
Child process of test_master_process.

A DriveMaster over python-can-remote, commanding until killed.

Usage: master_process.py WS_URL U1 U2. Prints 'moving' once both axes report
the commanded speed. A fault before that (a loaded host can starve a heartbeat)
is recovered; the drives' heartbeats are judged after 6 periods, as in-process.
"""
import sys
import time

from robot_driver import bus_config
from robot_driver.drive_master import DriveMaster

url, u1, u2 = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
master = DriveMaster(bus_config.load({'bus': {'interface': 'remote', 'channel': url,
                                              'heartbeat_multiplier': 6.0}}))
master.open()
master.enable()
announced = False
while True:
    state = master.joint_state()
    if state.fault and not announced:
        print(f'recovering from: {state.fault}', file=sys.stderr, flush=True)
        master.recover()
    master.command(u1, u2)
    velocity = master.joint_state().velocity
    if not announced and abs(velocity[0] - u1) < 0.01 * u1 and abs(velocity[1] - u2) < 0.01 * u2:
        print('moving', flush=True)
        announced = True
    time.sleep(0.01)
