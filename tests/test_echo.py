"""
echo: the message-to-YAML formatter, --field, and the tool as a process.

The formatter on nested/array messages.
"""
import array
from pathlib import Path
import re
import signal
import subprocess
import sys
import time

from needle_bag_tools.msg_yaml import get_field, message_to_dict, message_to_yaml, to_yaml
from needle_experiments.node_processes import ros_env, wait_for
from needle_steering_msgs.action import Steer
from needle_steering_msgs.msg import ControllerStatus, NeedleCommand, TipState, TrajectoryPoint
import pytest
from sensor_msgs.msg import JointState
from std_msgs.msg import UInt8MultiArray
import yaml

REPO = Path(__file__).resolve().parents[1]   # the checkout (tests only)

ECHO = REPO / 'ros2_ws' / 'install' / 'needle_bag_tools' / 'lib' / 'needle_bag_tools' / 'echo'


def tip_state():
    msg = TipState(insertion_depth=0.042, theta=-1.5, curvature=7.8125, valid=True)
    msg.header.stamp.sec, msg.header.stamp.nanosec = 12, 500
    msg.header.frame_id = 'needle_base'
    msg.pose.position.z = 0.085
    msg.pose.orientation.w = 1.0
    msg.covariance[7] = 1e-6
    return msg


# --- the formatter (pure) ------------------------------------------------------------------

def test_flat_message_exact_text():
    msg = NeedleCommand(u1=0.002, u2=-3.5)
    msg.header.stamp.sec, msg.header.stamp.nanosec = 7, 250
    assert message_to_yaml(msg) == (
        'header:\n'
        '  stamp:\n'
        '    sec: 7\n'
        '    nanosec: 250\n'
        "  frame_id: ''\n"
        'u1: 0.002\n'
        'u2: -3.5\n')


def test_nested_message_and_fixed_array():
    text = message_to_yaml(tip_state())
    assert text.startswith('header:\n  stamp:\n    sec: 12\n    nanosec: 500\n  frame_id: '
                           'needle_base\n')
    assert 'pose:\n  position:\n    x: 0.0\n    y: 0.0\n    z: 0.085\n  orientation:\n' in text
    assert '    w: 1.0\n' in text
    cov = re.search(r'^covariance:\n((?:- .*\n)+)', text, re.M).group(1).splitlines()
    assert len(cov) == 36 and cov[7] == '- 1.0e-06' and cov[0] == '- 0.0'
    assert '\ninsertion_depth: 0.042\ntheta: -1.5\ncurvature: 7.8125\n' in text
    assert text.endswith('\nvalid: true\n')
    # the text is YAML holding exactly the message's values, fields in message order
    data = yaml.safe_load(text)
    assert data == message_to_dict(tip_state())
    assert list(data) == list(TipState.get_fields_and_field_types())


def test_sequences_of_strings_numbers_and_messages():
    js = JointState(name=['insertion', 'rotation'], position=[0.01, -1.5])
    text = message_to_yaml(js)
    assert ('name:\n- insertion\n- rotation\nposition:\n- 0.01\n- -1.5\n'
            'velocity: []\neffort: []\n') in text
    goal = Steer.Goal(mode=Steer.Goal.MODE_TRAJECTORY, tolerance=0.001)
    goal.trajectory = [TrajectoryPoint(), TrajectoryPoint()]
    goal.trajectory[1].time_from_start.sec = 2
    goal.trajectory[1].position.z = 0.05
    text = message_to_yaml(goal)
    assert text.startswith('mode: 2\ntarget:\n  x: 0.0\n')
    assert ('trajectory:\n- time_from_start:\n    sec: 0\n    nanosec: 0\n  position:\n'
            in text)
    data = yaml.safe_load(text)
    assert data['trajectory'][1]['time_from_start'] == {'sec': 2, 'nanosec': 0}
    assert data['trajectory'][1]['position']['z'] == 0.05
    assert 'MODE_TRAJECTORY' not in text            # constants are not fields
    raw = UInt8MultiArray(data=array.array('B', [1, 2, 255]))
    assert yaml.safe_load(message_to_yaml(raw))['data'] == [1, 2, 255]


def test_strings_are_quoted_when_needed():
    status = ControllerStatus(reason='e_z <= 0: error stopped decreasing', law='1.5')
    data = yaml.safe_load(message_to_yaml(status))
    assert data['reason'] == 'e_z <= 0: error stopped decreasing' and data['law'] == '1.5'
    assert "law: '1.5'" in message_to_yaml(status)


def test_truncation_and_no_arr():
    text = message_to_yaml(tip_state(), truncate_length=3)
    assert "covariance:\n- 0.0\n- 0.0\n- 0.0\n- '...'\n" in text
    assert 'frame_id: nee...' in text
    assert "covariance: '<array type: float64, shape: (36,)>'" in message_to_yaml(tip_state(),
                                                                                  no_arr=True)
    assert "frame_id: '<string length: <11>>'" in message_to_yaml(tip_state(), no_str=True)
    assert len(re.findall(r'^- ', message_to_yaml(tip_state(), truncate_length=None), re.M)) == 36


def test_get_field():
    msg = tip_state()
    assert get_field(msg, 'insertion_depth') == 0.042
    assert get_field(msg, 'header.frame_id') == 'needle_base'
    assert get_field(msg, 'pose.position') is msg.pose.position
    assert get_field(msg, 'covariance.7') == 1e-6
    assert to_yaml(get_field(msg, 'pose.position')) == 'x: 0.0\ny: 0.0\nz: 0.085\n'
    assert to_yaml(get_field(msg, 'insertion_depth')) == '0.042\n'
    assert to_yaml(get_field(msg, 'header.frame_id')) == 'needle_base\n'
    with pytest.raises(ValueError, match="'posit'.*position, orientation"):
        get_field(msg, 'pose.posit')
    with pytest.raises(ValueError, match="no field 'x'"):
        get_field(msg, 'theta.x')
    with pytest.raises(ValueError, match='out of range'):
        get_field(msg, 'covariance.36')


# --- the tool, as its installed executable, against a publisher process --------------------------

PUBLISHER = r"""
import signal, sys, time, rclpy
from rclpy.signals import SignalHandlerOptions
from needle_steering_msgs.msg import TipState, TrackerSample

stop = []
for sig in (signal.SIGINT, signal.SIGTERM):
    signal.signal(sig, lambda *_: stop.append(1))
rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
node = rclpy.create_node('echo_test_publisher')
tips = node.create_publisher(TipState, '/test/tip_state', 10)
samples = node.create_publisher(TrackerSample, '/test/tracker', 10)
msg = TipState(insertion_depth=0.042, theta=-1.5, curvature=7.8125, valid=True)
msg.header.frame_id = 'needle_base'
msg.pose.position.z = 0.085
msg.covariance[7] = 1e-6
sample = TrackerSample(rms_error=2.5e-4, visible=True, frame_number=0)
sample.position.x, sample.position.y, sample.position.z = 0.001, 0.002, 0.085
print('publishing', flush=True)
while not stop:
    msg.header.stamp.sec += 1
    sample.frame_number += 1
    tips.publish(msg)
    samples.publish(sample)
    time.sleep(0.05)                      # 20 Hz
node.destroy_node()
rclpy.shutdown()
"""


class Proc:
    """A process with its stdout in LOG and its stderr in LOG.err."""

    def __init__(self, cmd, domain_id, log):
        self.log, self.err_log = log, log.with_suffix('.err')
        self._fh, self._err = open(log, 'wb'), open(self.err_log, 'wb')
        self.proc = subprocess.Popen([str(c) for c in cmd], env=ros_env(domain_id),
                                     stdin=subprocess.DEVNULL,
                                     stdout=self._fh, stderr=self._err)

    def text(self):
        return self.log.read_text(errors='replace')

    def err(self):
        return self.err_log.read_text(errors='replace')

    def wait(self, timeout=20):
        try:
            return self.proc.wait(timeout)
        finally:
            self._fh.close()
            self._err.close()

    def close(self, sig=signal.SIGINT):
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._fh.close()
        self._err.close()


def test_echo_tool_against_a_publisher(domain_id, tmp_path):
    pub = Proc([sys.executable, '-c', PUBLISHER], domain_id, tmp_path / 'pub.log')
    run = {
        'once': [ECHO, '/test/tip_state', '--once'],          # type from the graph
        'field': [ECHO, '/test/tracker', 'needle_steering_msgs/msg/TrackerSample', '--once',
                  '--field', 'position'],
        'rate': [ECHO, 'test/tip_state', '--rate', '2', '--field', 'insertion_depth'],
        'bad_field': [ECHO, '/test/tip_state', '--once', '--field', 'pose.nope'],
    }
    procs = {k: Proc(cmd, domain_id, tmp_path / f'{k}.log') for k, cmd in run.items()
             if k != 'rate'}
    try:
        for key in ('once', 'field', 'bad_field'):
            procs[key].wait(20)
        procs['rate'] = Proc(run['rate'], domain_id, tmp_path / 'rate.log')
        wait_for(lambda: '---' in procs['rate'].text(), 20, period=0.005,
                 what='the first --rate message')
        t0 = time.monotonic()
        time.sleep(2.0)
        procs['rate'].close(signal.SIGINT)
        window = time.monotonic() - t0
    finally:
        for p in procs.values():
            p.close()
        pub.close()

    once = procs['once']
    assert once.proc.returncode == 0, once.text() + once.err()
    text = once.text()
    assert text.count('---\n') == 1 and text.endswith('---\n'), text
    for line in ('  frame_id: needle_base', '    z: 0.085', '- 1.0e-06', 'insertion_depth: 0.042',
                 'theta: -1.5', 'curvature: 7.8125', 'valid: true'):
        assert line in text.splitlines(), f'{line!r} not in:\n{text}'
    assert yaml.safe_load(text.split('---\n')[0])['pose']['position'] == {'x': 0.0, 'y': 0.0,
                                                                          'z': 0.085}

    field = procs['field']
    assert field.proc.returncode == 0, field.text() + field.err()
    assert field.text() == 'x: 0.001\ny: 0.002\nz: 0.085\n---\n'

    rate = procs['rate']
    assert rate.proc.returncode == 0, rate.text() + rate.err()
    printed = rate.text().split('---\n')[:-1]
    assert all(p == '0.042\n' for p in printed), rate.text()
    print(f'--rate 2 over {window:.2f} s of a 20 Hz topic printed {len(printed)} messages')
    assert 3 <= len(printed) <= 2 + 2 * window, rate.text()        # unthrottled: ~40

    bad = procs['bad_field']
    assert bad.proc.returncode == 1 and "'nope'" in bad.err() and bad.text() == '', \
        bad.text() + bad.err()


def test_echo_times_out_on_a_silent_topic(domain_id, tmp_path):
    done = subprocess.run([str(ECHO), '/test/nothing', 'std_msgs/msg/String', '--once',
                           '--timeout', '1.5',
                           '--qos-reliability', 'reliable', '--qos-durability', 'volatile'],
                          env=ros_env(domain_id), capture_output=True, text=True, timeout=30)
    assert done.returncode == 1 and 'no message on /test/nothing' in done.stderr, done.stderr
