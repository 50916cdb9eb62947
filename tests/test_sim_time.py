"""
The graph on simulated time: ``use_sim_time`` on every node, the test publishing /clock.

The clock runs at real rate from START, 1000 s after the epoch, so that an age judged against
the wall clock (some 1.7e9 s later) would refuse every command and drop every sample.
"""
import threading
import time

from needle_common import topics
from needle_common.conversions import sec_to_stamp, stamp_to_sec
from needle_experiments.trial_analysis import read_bag, TOPICS
from needle_steering_msgs.action import Steer
import pytest
from rosgraph_msgs.msg import Clock

pytestmark = pytest.mark.slow
START = 1000.0                  # [s] since the epoch
PERIOD = 0.005                  # [s] between /clock messages
TARGET = (0.005, -0.005, 0.06)  # [m] in needle_base: a short insertion
SUCCEEDED = (Steer.Result.REASON_PASSED_TARGET, Steer.Result.REASON_WITHIN_TOLERANCE)


class SimClock:
    """Publishes /clock from a thread of its own: real rate, START at its start."""

    def __init__(self, node):
        self.pub = node.create_publisher(Clock, '/clock', 1)
        self.started = time.monotonic()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def now(self) -> float:
        return START + time.monotonic() - self.started

    def _run(self):
        while not self._stop.wait(PERIOD):
            self.pub.publish(Clock(clock=sec_to_stamp(self.now())))

    def close(self):
        self._stop.set()
        self._thread.join(1.0)


def command_path(bag):
    """Return the driver's latest command-path diagnostics values."""
    return [{kv.key: kv.value for kv in s.values} for d in bag[topics.DIAGNOSTICS]
            for s in d.status if s.name == 'robot_driver: command path'][-1]


def test_on_sim_time_no_command_is_refused_and_the_goal_succeeds(table1_trial, test_node,
                                                                 tmp_path):
    clock = SimClock(test_node.node)            # the nodes start on it
    try:
        trial = table1_trial(target=TARGET, use_sim_time=True)
        result = trial.result(120.0)
        time.sleep(1.5)                         # the driver's next periodic diagnostics (1 s)
        trial.close()
        ended = clock.now()
    finally:
        clock.close()
    bag = read_bag(tmp_path / 'bag', TOPICS + (topics.DIAGNOSTICS, topics.JOINT_STATES))
    print(f'result: {result.reason}, final sensed error {result.final_error_norm * 1e3:.3f} mm, '
          f'{result.duration:.1f} s')
    for name in (topics.NEEDLE_COMMAND, topics.TIP_STATE, topics.JOINT_STATES,
                 topics.TRACKER_SAMPLE, topics.GROUND_TRUTH):
        stamps = [stamp_to_sec(m.header.stamp) for m in bag[name]]
        assert stamps and START <= min(stamps) and max(stamps) <= ended, name   # on /clock
    assert {m.header.frame_id for m in bag[topics.NEEDLE_COMMAND]} == {topics.TIP_FRAME}
    values = command_path(bag)
    print(f"driver: {values['received_total']} commands received, "
          f"{values['refused_stale_total']} refused for their age")
    assert int(values['received_total']) > 100 and int(values['refused_stale_total']) == 0
    depth = [m.insertion_depth for m in bag[topics.GROUND_TRUTH]]
    assert depth[-1] - depth[0] > 0.05                      # the needle moved
    assert result.reason_code in SUCCEEDED and result.final_error_norm < 1e-3
