"""
bag_info on bags of known content, and what a killed recorder leaves: scan and recovery.

The bags here are written directly with the recorder's writer (as the recorder writes them,
flushed with its bag_flush.flush), so every count and time is known exactly. The
"killed" bags are copies of the storage file taken before the writer closed it, cut at
arbitrary bytes: what the disk holds after a SIGKILL at that moment.
"""
import functools
import json
from pathlib import Path
import shutil
import subprocess

from needle_bag_tools.bag_flush import flush
from needle_bag_tools.bag_info import bag_summary, format_summary
from needle_bag_tools.bag_recovery import recover_bag, scan_bag
from needle_bag_tools.interface_types import TypeRegistry
from needle_bag_tools.rosbag2_writer import Rosbag2Writer
from needle_steering_msgs.msg import TipState
import pytest
from rclpy.serialization import serialize_message
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin
from sensor_msgs.msg import JointState

REPO = Path(__file__).resolve().parents[1]   # the checkout (tests only)

BAG_INFO = (REPO / 'ros2_ws' / 'install' / 'needle_bag_tools' / 'lib' / 'needle_bag_tools'
            / 'bag_info')
T0 = 1_700_000_000_000_000_000
TOPICS = {'/estimator/tip_state': 'needle_steering_msgs/msg/TipState',
          '/robot/joint_states': 'sensor_msgs/msg/JointState'}


@functools.lru_cache(maxsize=None)
def payload(topic, i):
    if topic == '/estimator/tip_state':
        msg = TipState(insertion_depth=0.001 * i, valid=True)
    else:
        msg = JointState(name=['insertion'], position=[0.01 * i])
    msg.header.stamp.sec = i
    return serialize_message(msg)


def write_bag(path, storage, n_tip=30, n_joint=12, close=True, flush_every=5):
    """Write a bag like the recorder does; with close=False return the open writer."""
    reg = TypeRegistry()
    writer = Rosbag2Writer(path, version=9, storage_plugin=StoragePlugin[storage.upper()])
    writer.open()
    conns = {}
    for topic, msgtype in TOPICS.items():
        text, digest = reg.message_definition(msgtype)
        conns[topic] = writer.add_connection(topic, msgtype, msgdef=text, rihs01=digest)
    plan = sorted([(T0 + i * 10_000_000, '/estimator/tip_state', i) for i in range(n_tip)]
                  + [(T0 + 5_000_000 + i * 25_000_000, '/robot/joint_states', i)
                     for i in range(n_joint)])
    for k, (stamp, topic, i) in enumerate(plan, 1):
        raw = payload(topic, i)
        writer.write(conns[topic], stamp, raw)
        if k % flush_every == 0:                  # the recorder's --flush-interval
            flush(writer)
    if close:
        writer.close()
    return writer, plan


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_summary_of_a_finished_bag(tmp_path, storage):
    bag = tmp_path / 'bag'
    _, plan = write_bag(bag, storage)
    s = bag_summary(bag)
    assert s['finished'] and s['storage'] == storage and s['message_count'] == 42
    assert (s['start_ns'] == T0 and s['end_ns'] == plan[-1][0]
            and s['duration_ns'] == plan[-1][0] - T0)
    assert {t['name']: (t['type'], t['count'], t['serialization_format'])
            for t in s['topics']} == {
        '/estimator/tip_state': (TOPICS['/estimator/tip_state'], 30, 'cdr'),
        '/robot/joint_states': (TOPICS['/robot/joint_states'], 12, 'cdr')}
    text = format_summary(s)
    assert f'Storage id:        {storage}\n' in text
    assert 'Duration:          0.290000000s\n' in text       # last message at T0 + 290 ms
    assert f'({T0 // 10**9}.000000000)' in text
    assert 'Messages:          42\n' in text
    assert 'Topic: /estimator/tip_state | Type: needle_steering_msgs/msg/TipState | Count: 30 | ' \
           'Serialization Format: cdr' in text
    assert 'Topic: /robot/joint_states  | Type: sensor_msgs/msg/JointState        | Count: 12 | ' \
           'Serialization Format: cdr' in text


def test_installed_executable_text_and_json(tmp_path):
    bag = tmp_path / 'bag'
    write_bag(bag, 'mcap')
    done = subprocess.run([str(BAG_INFO), str(bag / 'bag.mcap')], capture_output=True, text=True,
                          timeout=30)
    assert done.returncode == 0, done.stderr
    assert 'Files:             bag.mcap\n' in done.stdout and 'Count: 30' in done.stdout
    done = subprocess.run([str(BAG_INFO), str(bag), '--json'], capture_output=True, text=True,
                          timeout=30)
    assert json.loads(done.stdout)['message_count'] == 42
    done = subprocess.run([str(BAG_INFO), str(tmp_path / 'nothing')], capture_output=True,
                          text=True, timeout=30)
    assert done.returncode == 1 and 'no such bag' in done.stderr


def killed_copy(tmp_path, storage, cut=None):
    """
    Copy the bag directory as a SIGKILL would leave it.

    Storage file only, maybe cut at byte CUT.
    """
    live = tmp_path / 'live'
    live.parent.mkdir(parents=True, exist_ok=True)
    writer, plan = write_bag(live, storage, close=False)
    dead = tmp_path / 'dead'
    dead.mkdir(parents=True)
    name = 'live.mcap' if storage == 'mcap' else 'live.db3'
    shutil.copy(live / name, dead / ('dead' + name[4:]))
    writer.abort()
    if cut is not None:
        data = (dead / ('dead' + name[4:])).read_bytes()
        (dead / ('dead' + name[4:])).write_bytes(data[:cut])
    return dead, plan


def test_killed_mcap_bag_is_refused_by_readers_but_scanned_and_recovered(tmp_path):
    dead, plan = killed_copy(tmp_path, 'mcap')
    with pytest.raises(Exception):                 # no metadata.yaml, no footer
        with AnyReader([dead]):
            pass
    scan = scan_bag(dead)
    assert not scan.finished
    # every flushed chunk (5 messages each) is there; the open chunk is not
    assert scan.message_count == 40
    s = bag_summary(dead)
    assert not s['finished'] and 'UNFINISHED' in format_summary(s) and s['message_count'] == 40
    out = tmp_path / 'fixed'
    recover_bag(dead, out)
    with AnyReader([out]) as reader:
        got = [(c.topic, t, bytes(raw)) for c, t, raw in reader.messages()]
    assert got == [(topic, stamp, payload(topic, i)) for stamp, topic, i in plan[:40]]


@pytest.mark.parametrize('fraction', [0.35, 0.6, 0.97])
def test_mcap_cut_mid_record_keeps_every_complete_chunk(tmp_path, fraction):
    size = killed_copy(tmp_path / 'whole', 'mcap')[0].joinpath('dead.mcap').stat().st_size
    cut = int(size * fraction)
    dead, plan = killed_copy(tmp_path, 'mcap', cut=cut)
    scan = scan_bag(dead)
    assert 0 < scan.message_count < 40 and scan.message_count % 5 == 0
    assert scan.readable_bytes <= cut
    out = tmp_path / 'fixed'
    recover_bag(dead, out)
    from mcap_ros2.reader import read_ros2_messages
    got = [(m.channel.topic, m.log_time_ns) for m in read_ros2_messages(str(out / 'fixed.mcap'))]
    assert got == [(topic, stamp) for stamp, topic, _ in plan[:scan.message_count]]


def test_killed_sqlite3_bag_keeps_committed_rows(tmp_path):
    dead, plan = killed_copy(tmp_path, 'sqlite3')
    scan = scan_bag(dead)
    # last commit after message 40
    assert scan.storage == 'sqlite3' and scan.message_count == 40
    done = subprocess.run([str(BAG_INFO), str(dead), '--recover'], capture_output=True, text=True,
                          timeout=30)
    assert done.returncode == 0, done.stdout + done.stderr
    with AnyReader([tmp_path / 'dead_recovered']) as reader:
        got = [(c.topic, t, bytes(raw)) for c, t, raw in reader.messages()]
    assert got == [(topic, stamp, payload(topic, i)) for stamp, topic, i in plan[:40]]
