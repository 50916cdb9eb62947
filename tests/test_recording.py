"""
The recorder, run as its colcon-installed executable, against a publisher process.

A bag it records reads back with two independent readers (rosbags' AnyReader and
mcap-ros2-support) and rclpy's own typesupport, with the right contents and counts;
bag_info summarises it; sqlite3 and --exclude work; a SIGTERM mid-run keeps >= 99 %
of what was published before it; a SIGKILL leaves an unfinished bag whose flushed
part bag_info --recover turns into a readable bag.
"""
import array
import json
import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import time

from needle_experiments.node_processes import ros_env, wait_for
import numpy as np
import pytest
from rclpy.serialization import deserialize_message

REPO = Path(__file__).resolve().parents[1]   # the checkout (tests only)

BIN = REPO / 'ros2_ws' / 'install' / 'needle_bag_tools' / 'lib' / 'needle_bag_tools'
RECORD, BAG_INFO = BIN / 'record', BIN / 'bag_info'

# Message contents as a function of the index i, shared by the publisher process (as source)
# and the checks here (exec'd): one definition of what "the published messages" are.
CONTENT = r"""
from needle_steering_msgs.msg import NeedleCommand, TipState, TrackerSample
from sensor_msgs.msg import JointState


def _header(msg, i):
    msg.header.stamp.sec = 1000 + i          # the index, recoverable from any message
    msg.header.stamp.nanosec = 7 * i
    msg.header.frame_id = 'needle_base'
    return msg


def tip_state(i):
    msg = _header(TipState(insertion_depth=0.0005 * i, theta=-0.01 * i, curvature=7.8125,
                           valid=i % 2 == 0), i)
    msg.pose.position.z = 0.001 * i
    msg.pose.orientation.w = 1.0
    msg.covariance = [i + k / 100.0 for k in range(36)]
    return msg


def needle_command(i):
    return _header(NeedleCommand(u1=0.001 * i, u2=-0.5 * i), i)


def tracker_sample(i):
    msg = _header(TrackerSample(rms_error=1e-4, visible=i % 3 != 0, frame_number=i), i)
    msg.position.x, msg.position.y, msg.position.z = 1e-3 * i, 2e-3 * i, 3e-3 * i
    msg.tangent.z = 1.0
    return msg


def joint_state(i):
    return _header(JointState(name=['insertion', 'rotation'], position=[0.001 * i, 0.1 * i]), i)


TOPICS = {
    '/estimator/tip_state': ('needle_steering_msgs/msg/TipState', tip_state),
    '/needle/command': ('needle_steering_msgs/msg/NeedleCommand', needle_command),
    '/tracker/tip_sample': ('needle_steering_msgs/msg/TrackerSample', tracker_sample),
    '/robot/joint_states': ('sensor_msgs/msg/JointState', joint_state),
}
"""

# argv: COUNT (0 = until SIGINT/SIGTERM) RATE_HZ LOG_JSON [TOPICS THAT MUST HAVE A SUBSCRIBER,
# comma-separated]
PUBLISHER = CONTENT + r"""
import json, signal, sys, time
import rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions


count, rate, log_path = int(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
await_topics = sys.argv[4].split(',') if len(sys.argv) > 4 else list(TOPICS)
stop = []
for sig in (signal.SIGINT, signal.SIGTERM):
    signal.signal(sig, lambda *_: stop.append(1))
rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
node = rclpy.create_node('recording_test_publisher')
qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                 durability=DurabilityPolicy.VOLATILE)
pubs = {t: node.create_publisher(type(make(0)), t, qos) for t, (_, make) in TOPICS.items()}
end = time.monotonic() + 20
while not stop and time.monotonic() < end and any(
        pubs[t].get_subscription_count() == 0 for t in await_topics):
    time.sleep(0.02)
if any(pubs[t].get_subscription_count() == 0 for t in await_topics):
    print('no subscriber matched', flush=True)
    sys.exit(3)
time.sleep(0.5)              # let the subscriber's side of the match settle
print('publishing', flush=True)
times, i, period = [], 0, 1.0 / rate
next_t = time.monotonic()
while not stop and (count == 0 or i < count):
    for topic, (_, make) in TOPICS.items():
        pubs[topic].publish(make(i))
    times.append(time.monotonic())   # every message of tick i was handed to DDS before this
    i += 1
    next_t += period
    time.sleep(max(0.0, next_t - time.monotonic()))
with open(log_path, 'w') as fh:
    json.dump({'count': i, 'times': times}, fh)
print(f'published {i}', flush=True)
time.sleep(1.0 if count else 0.0)    # reliable delivery of the last ones before the writers go
node.destroy_node()
rclpy.shutdown()
"""

content = {}
exec(CONTENT, content)          # noqa: S102 - our own source, above
TOPICS = content['TOPICS']


def is_message(value):
    return hasattr(type(value), 'get_fields_and_field_types')


def assert_same(expected, got, path='msg'):
    """Field-by-field equality of an rclpy message and any reader's deserialised object."""
    if is_message(expected):
        for name in type(expected).get_fields_and_field_types():
            assert_same(getattr(expected, name), getattr(got, name), f'{path}.{name}')
    elif isinstance(expected, (list, tuple, array.array, np.ndarray)):
        expected, got = list(expected), list(got)
        assert len(got) == len(expected), f'{path}: length {len(got)} != {len(expected)}'
        for k, (e, g) in enumerate(zip(expected, got)):
            assert_same(e, g, f'{path}[{k}]')
    else:
        assert got == expected, f'{path}: {got!r} != {expected!r}'


def index_of(msg):
    return msg.header.stamp.sec - 1000


class Proc:
    """A tool or publisher process with its output in a log file."""

    def __init__(self, cmd, domain_id, log):
        self.log = Path(log)
        self._fh = open(self.log, 'wb')
        self.proc = subprocess.Popen([str(c) for c in cmd], env=ros_env(domain_id),
                                     stdin=subprocess.DEVNULL, stdout=self._fh,
                                     stderr=subprocess.STDOUT)

    def text(self):
        return self.log.read_text(errors='replace')

    def signal(self, sig, timeout=15):
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            return self.proc.wait(timeout)
        finally:
            self._fh.close()

    def wait(self, timeout):
        try:
            return self.proc.wait(timeout)
        finally:
            self._fh.close()

    def close(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        self._fh.close()


def publisher(domain_id, tmp, count, rate, await_topics=TOPICS):
    return Proc([sys.executable, '-c', PUBLISHER, count, rate, tmp / 'published.json',
                 ','.join(await_topics)],
                domain_id, tmp / 'publisher.log')


def wait_subscribed(rec, topics, timeout=15):
    wait_for(lambda: all(f'subscribed to {t} ' in rec.text() for t in topics), timeout,
             what=f'the recorder to subscribe to {topics}: {rec.text()}')


def record_bag(domain_id, tmp, count, rate=100.0, extra=(), out_name='bag', expect=TOPICS):
    """Record COUNT ticks of every topic; return (bag path, recorder output)."""
    bag = tmp / out_name
    rec = Proc([RECORD, '-o', bag, *extra], domain_id, tmp / 'record.log')
    pub = publisher(domain_id, tmp, count, rate, expect)
    try:
        wait_subscribed(rec, expect)
        assert pub.wait(30) == 0, pub.text()
        time.sleep(0.3)
        assert rec.signal(signal.SIGINT) == 0, rec.text()
    finally:
        pub.close()
        rec.close()
    return bag, rec.text()


N = 60      # ticks: N messages on each of the 4 topics


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    """One MCAP bag recorded with the default --all, shared by the read-back checks."""
    tmp = tmp_path_factory.mktemp('recorded')
    domain = 1 + (os.getpid() * 7 + 171) % 200
    bag, out = record_bag(domain, tmp, N)
    return bag, out


def test_recorder_prints_path_and_counts(recorded):
    bag, out = recorded
    assert f'recording to {bag} (mcap)' in out
    for topic, (msgtype, _) in TOPICS.items():
        assert re.search(rf'^\s+{re.escape(topic)}\s+{N}\s+{re.escape(msgtype)}$', out, re.M), out
    assert (bag / 'metadata.yaml').is_file() and (bag / 'bag.mcap').is_file()


def test_read_back_with_rosbags_anyreader(recorded):
    from rosbags.highlevel import AnyReader
    bag, _ = recorded
    seen = {t: [] for t in TOPICS}
    with AnyReader([bag]) as reader:        # definitions from the bag itself, no typestore given
        conns = [c for c in reader.connections if c.topic in TOPICS]
        assert {c.topic: c.msgtype for c in conns} == {t: m for t, (m, _) in TOPICS.items()}
        for conn, stamp, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            i = index_of(msg)
            expected = TOPICS[conn.topic][1](i)
            assert_same(expected, msg, f'{conn.topic}#{i}')
            # the stored bytes are what rclpy's own typesupport reads back as the published message
            assert deserialize_message(bytes(raw), type(expected)) == expected, f'{conn.topic}#{i}'
            # and canonical CDR: rosbags' serialisation plus the wire's padding to 4 bytes
            canonical = reader.typestore.serialize_cdr(msg, conn.msgtype)
            assert (bytes(raw[:len(canonical)]) == bytes(canonical)
                    and len(raw) - len(canonical) < 4)
            assert not any(raw[len(canonical):]), f'{conn.topic}#{i}: padding is not zero'
            assert abs(stamp - time.time_ns()) < 120e9        # the receive time, not header.stamp
            seen[conn.topic].append(i)
    for topic, indices in seen.items():
        assert sorted(indices) == list(range(N)), f'{topic}: {len(indices)} messages'


def test_read_back_with_mcap_ros2(recorded):
    from mcap_ros2.reader import read_ros2_messages
    bag, _ = recorded
    seen = {t: [] for t in TOPICS}
    for m in read_ros2_messages(str(bag / 'bag.mcap'), topics=list(TOPICS)):
        assert m.schema.name == TOPICS[m.channel.topic][0] and m.schema.encoding == 'ros2msg'
        i = index_of(m.ros_msg)
        assert_same(TOPICS[m.channel.topic][1](i), m.ros_msg, f'{m.channel.topic}#{i}')
        seen[m.channel.topic].append(i)
    for topic, indices in seen.items():
        assert sorted(indices) == list(range(N)), f'{topic}: {len(indices)} messages'


def test_metadata_counts_types_and_hashes(recorded):
    import yaml
    from needle_bag_tools.interface_types import installed_type_hash
    bag, _ = recorded
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    topics = {t['topic_metadata']['name']: t for t in info['topics_with_message_count']}
    for topic, (msgtype, _) in TOPICS.items():
        meta = topics[topic]
        assert meta['message_count'] == N
        assert meta['topic_metadata']['type'] == msgtype
        assert meta['topic_metadata']['serialization_format'] == 'cdr'
        assert meta['topic_metadata']['type_description_hash'] == installed_type_hash(msgtype)
        assert meta['topic_metadata']['offered_qos_profiles'][0]['reliability'] == 'reliable'
    assert info['message_count'] == sum(t['message_count'] for t in topics.values())
    assert info['ros_distro'] == 'jazzy'


def test_mcap_channels_carry_rosbag2s_metadata(recorded):
    """topic_type_hash and offered_qos_profiles on every channel, as rosbag2's MCAP plugin."""
    from mcap.reader import make_reader
    from needle_bag_tools.interface_types import installed_type_hash
    bag, _ = recorded
    with open(bag / 'bag.mcap', 'rb') as fh:
        channels = {c.topic: c.metadata for c in make_reader(fh).get_summary().channels.values()}
    for topic, (msgtype, _) in TOPICS.items():
        assert channels[topic]['topic_type_hash'] == installed_type_hash(msgtype), topic
        assert 'reliability: reliable' in channels[topic]['offered_qos_profiles'], topic


def test_bag_info_on_recorded_bag(recorded):
    bag, _ = recorded
    done = subprocess.run([str(BAG_INFO), str(bag)], capture_output=True, text=True, timeout=30)
    assert done.returncode == 0, done.stderr
    out = done.stdout
    assert re.search(r'^Storage id:\s+mcap$', out, re.M), out
    assert re.search(r'^Files:\s+bag\.mcap$', out, re.M), out
    total = int(re.search(r'^Messages:\s+(\d+)$', out, re.M).group(1))
    assert total >= 4 * N
    for topic, (msgtype, _) in TOPICS.items():
        assert re.search(rf'Topic: {re.escape(topic)}\s+\| Type: {re.escape(msgtype)}\s+\| '
                         rf'Count: +{N} \| Serialization Format: cdr', out), out
    assert re.search(r'^Duration:\s+\d+\.\d{9}s$', out, re.M), out
    assert 'UNFINISHED' not in out


def test_sqlite3_storage_exclude_and_header_stamps(domain_id, tmp_path):
    from rosbags.highlevel import AnyReader
    kept = {t: v for t, v in TOPICS.items() if t != '/robot/joint_states'}
    bag, out = record_bag(domain_id, tmp_path, 20, expect=kept,
                          extra=['--storage', 'sqlite3', '--exclude', '^/robot/',
                                 '--use-header-stamp'])
    assert (bag / 'bag.db3').is_file() and (bag / 'metadata.yaml').is_file()
    assert '/robot/joint_states' not in out
    counts = {}
    with AnyReader([bag]) as reader:
        assert '/robot/joint_states' not in {c.topic for c in reader.connections}
        for conn, stamp, raw in reader.messages(connections=[c for c in reader.connections
                                                             if c.topic in kept]):
            msg = reader.deserialize(raw, conn.msgtype)
            assert_same(TOPICS[conn.topic][1](index_of(msg)), msg)
            # --use-header-stamp
            assert stamp == msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
    assert counts == {t: 20 for t in kept}


def _published_before(tmp, t_kill):
    log = json.loads((tmp / 'published.json').read_text())
    return {i for i, t in enumerate(log['times']) if t < t_kill}, log['count']


def _run_until_killed(domain_id, tmp, sig, rate=200.0, run_for=2.0):
    """
    Record while 4 topics flow at RATE Hz, send SIG to the recorder mid-stream.

    Returns (bag, recorder exit code, recorder output, indices published before the kill,
    total published).
    """
    bag = tmp / 'bag'
    rec = Proc([RECORD, '-o', bag], domain_id, tmp / 'record.log')
    pub = publisher(domain_id, tmp, 0, rate)
    try:
        wait_subscribed(rec, TOPICS)
        wait_for(lambda: 'publishing' in pub.text(), 20, what=f'the publisher: {pub.text()}')
        time.sleep(run_for)
        t_kill = time.monotonic()
        code = rec.signal(sig)
        time.sleep(0.3)                      # messages keep flowing after the kill
        assert pub.signal(signal.SIGINT) == 0, pub.text()
    finally:
        pub.close()
        rec.close()
    before, total = _published_before(tmp, t_kill)
    assert total > len(before) > 0.8 * rate * run_for, (total, len(before))
    return bag, code, rec.text(), before, total


def _indices_in(reader_messages):
    got = {t: set() for t in TOPICS}
    for topic, msg in reader_messages:
        if topic in got:
            got[topic].add(index_of(msg))
    return got


def test_sigterm_mid_run_keeps_99_percent(domain_id, tmp_path):
    from mcap_ros2.reader import read_ros2_messages
    from rosbags.highlevel import AnyReader
    bag, code, out, before, _ = _run_until_killed(domain_id, tmp_path, signal.SIGTERM)
    assert code == 0, out
    assert (bag / 'metadata.yaml').is_file(), out       # finished cleanly
    with AnyReader([bag]) as reader:
        got = _indices_in((c.topic, reader.deserialize(raw, c.msgtype))
                          for c, _, raw in reader.messages())
    again = _indices_in((m.channel.topic, m.ros_msg)
                        for m in read_ros2_messages(str(bag / 'bag.mcap')))
    assert again == got                                 # the second reader sees the same bag
    published = len(before) * len(TOPICS)
    kept = sum(len(got[t] & before) for t in TOPICS)
    fraction = kept / published
    print(f'SIGTERM mid-run at 200 Hz x {len(TOPICS)} topics: kept {kept} of {published} messages '
          f'published before the signal = {fraction:.4%}')
    assert fraction >= 0.99


def test_sigkill_leaves_a_recoverable_bag(domain_id, tmp_path):
    from mcap_ros2.reader import read_ros2_messages
    from rosbags.highlevel import AnyReader
    bag, code, out, before, _ = _run_until_killed(domain_id, tmp_path, signal.SIGKILL)
    assert code == -signal.SIGKILL
    assert not (bag / 'metadata.yaml').exists() and (bag / 'bag.mcap').stat().st_size > 0
    # bag_info says it is unfinished and counts what the file holds
    info = subprocess.run([str(BAG_INFO), str(bag)], capture_output=True, text=True, timeout=30)
    assert info.returncode == 0 and 'UNFINISHED' in info.stdout, info.stdout + info.stderr
    counted = int(re.search(r'^Messages:\s+(\d+)$', info.stdout, re.M).group(1))
    fixed = tmp_path / 'bag_recovered'
    done = subprocess.run([str(BAG_INFO), str(bag), '--recover'], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0, done.stdout + done.stderr
    assert (fixed / 'metadata.yaml').is_file()
    with AnyReader([fixed]) as reader:
        assert reader.message_count == counted
        got = _indices_in((c.topic, reader.deserialize(raw, c.msgtype))
                          for c, _, raw in reader.messages())
    again = _indices_in((m.channel.topic, m.ros_msg)
                        for m in read_ros2_messages(str(fixed / 'bag_recovered.mcap')))
    assert again == got
    published = len(before) * len(TOPICS)
    kept = sum(len(got[t] & before) for t in TOPICS)
    # everything published up to the last flush (--flush-interval 0.2 s) survives; allow 0.5 s
    lost_allowed = int(200 * 0.5) * len(TOPICS)
    print(f'SIGKILL mid-run at 200 Hz x {len(TOPICS)} topics: recovered {kept} of {published} '
          f'messages published before the kill = {kept / published:.4%} (lost {published - kept})')
    assert kept >= published - lost_allowed
    for topic in TOPICS:       # what survives is a prefix: nothing missing in the middle
        assert got[topic] == set(range(len(got[topic]))), topic


def test_topic_selection_like_ros2_bag_record():
    from types import SimpleNamespace
    from needle_bag_tools.record_node import Recorder, parse_args

    def wanted(args, name):
        return Recorder._wanted(SimpleNamespace(opts=parse_args(args)), name)

    # --all by default
    assert wanted([], '/estimator/tip_state') and wanted(['-a'], '/diagnostics')
    assert not wanted([], '/controller/steer/_action/feedback')                        # hidden
    assert wanted(['--include-hidden-topics'], '/controller/steer/_action/feedback')
    assert not wanted(['--exclude', '^/robot/'], '/robot/joint_states')
    assert wanted(['--exclude', '^/robot/'], '/needle/command')
    # explicit topics
    only = ['needle/command', '/tracker/tip_sample']
    assert wanted(only, '/needle/command') and wanted(only, '/tracker/tip_sample')
    assert not wanted(only, '/estimator/tip_state')
    assert (wanted(['-e', '^/estimator/'], '/estimator/tip_state')
            and not wanted(['-e', '^/estimator/'], '/x'))
    opts = parse_args(['-o', 'out', '-s', 'sqlite3'])
    assert opts.output == Path('out').absolute() and opts.storage == 'sqlite3'
    assert parse_args([]).output.name.startswith('rosbag2_')
