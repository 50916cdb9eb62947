"""
The graph on simulated time: ``use_sim_time`` on every node, a /clock of the test's.

The clock runs at real rate from START, 1000 s after the epoch, so that an age judged against
the wall clock (some 1.7e9 s later) would refuse every command and drop every sample.
"""
from pathlib import Path
import re
import subprocess
import sys
import time

from needle_bringup import scheduling
from needle_common import topics
from needle_common.conversions import stamp_to_sec
from needle_experiments.node_processes import ros_env
from needle_experiments.trial_analysis import read_bag, TOPICS
from needle_steering_msgs.action import Steer
import pytest

pytestmark = pytest.mark.slow
START = 1000.0                  # [s] since the epoch
PERIOD = 0.005                  # [s] between /clock messages
TARGET = (0.005, -0.005, 0.06)  # [m] in needle_base: a short insertion
SUCCEEDED = (Steer.Result.REASON_PASSED_TARGET, Steer.Result.REASON_WITHIN_TOLERANCE)
CLOCK_SOURCE = Path(__file__).with_name('clock_source.py')


@pytest.fixture
def sim_clock(domain_id):
    """
    Publish /clock from a process at the sim plant's (hardware) priority; stopped after.

    Yields the clock's time now [s], as a function.
    """
    child = subprocess.Popen([sys.executable, str(CLOCK_SOURCE), str(START), str(PERIOD)],
                             env=ros_env(domain_id), stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == 'ready'
        t0 = time.monotonic()
        print(scheduling.realtime(child.pid, scheduling.HARDWARE_RT_PRIORITY)
              or f'/clock at SCHED_FIFO {scheduling.HARDWARE_RT_PRIORITY}')
        yield lambda: START + time.monotonic() - t0
    finally:
        child.kill()
        child.wait()


def command_path(bag):
    """Return the driver's latest command-path diagnostics values."""
    return [{kv.key: kv.value for kv in s.values} for d in bag[topics.DIAGNOSTICS]
            for s in d.status if s.name == 'robot_driver: command path'][-1]


def test_on_sim_time_commands_are_aged_on_the_clock_and_the_goal_succeeds(
        sim_clock, table1_trial, tmp_path):
    trial = table1_trial(target=TARGET, use_sim_time=True)      # on the running /clock
    result = trial.result(120.0)
    time.sleep(1.5)                             # the driver's next periodic diagnostics (1 s)
    trial.close()
    ended = sim_clock()
    bag = read_bag(tmp_path / 'bag', TOPICS + (topics.DIAGNOSTICS, topics.JOINT_STATES))
    print(f'result: {result.reason}, final sensed error {result.final_error_norm * 1e3:.3f} mm, '
          f'{result.duration:.1f} s')
    for name in (topics.NEEDLE_COMMAND, topics.TIP_STATE, topics.JOINT_STATES,
                 topics.TRACKER_SAMPLE, topics.GROUND_TRUTH):
        stamps = [stamp_to_sec(m.header.stamp) for m in bag[name]]
        assert stamps and START <= min(stamps) and max(stamps) <= ended, name   # on /clock
    assert {m.header.frame_id for m in bag[topics.NEEDLE_COMMAND]} == {topics.TIP_FRAME}
    values = command_path(bag)
    received, stale = int(values['received_total']), int(values['refused_stale_total'])
    ages = [float(a) for a in re.findall(r'command stamped (\S+) s ago refused',
                                         (trial.logs / 'robot_driver.log').read_text())]
    print(f'driver: {received} commands received, {stale} refused for their age {ages} s')
    # Ages judged against the wall clock would refuse every command, each some 1.7e9 s old; a
    # host pause may delay one past command_timeout (0.1 s), which the driver rightly refuses.
    assert received > 100 and stale <= 0.01 * received
    assert all(abs(a) < 10.0 for a in ages)
    depth = [m.insertion_depth for m in bag[topics.GROUND_TRUTH]]
    assert depth[-1] - depth[0] > 0.05                      # the needle moved
    assert result.reason_code in SUCCEEDED and result.final_error_norm < 1e-3
