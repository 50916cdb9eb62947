"""
Rosbag2Writer on the installed rosbags: what rosbag2 (Jazzy) writes, read back with other readers.

The MCAP file is read with mcap's own reader, the sqlite3 file with sqlite3, the bags
with rosbags' AnyReader (which checks every non-empty hash against the stored definition).
"""
import sqlite3

from mcap.reader import make_reader
from needle_bag_tools.bag_recovery import recover_bag
from needle_bag_tools.rosbag2_writer import ros_distro, Rosbag2Writer
import pytest
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin
from rosbags.typesys import get_typestore, Stores
import yaml

STORE = get_typestore(Stores.ROS2_JAZZY)
STRING = 'std_msgs/msg/String'
POINT = 'geometry_msgs/msg/Point'


def write(path, storage):
    """Write /known (hash from the typestore) and /unknown (definition only), one message each."""
    writer = Rosbag2Writer(path, version=9, storage_plugin=StoragePlugin[storage.upper()])
    writer.open()
    known = writer.add_connection('/known', STRING, typestore=STORE)
    text, _ = STORE.generate_msgdef(POINT, ros_version=2)
    unknown = writer.add_connection('/unknown', POINT, msgdef=text, rihs01='')
    writer.write(known, 1, bytes(STORE.serialize_cdr(STORE.types[STRING](data='a'), STRING)))
    writer.write(unknown, 2, bytes(STORE.serialize_cdr(
        STORE.types[POINT](x=1.0, y=2.0, z=3.0), POINT)))
    writer.close()
    return yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']


def read_back(path):
    """Return {topic: decoded message} through AnyReader."""
    with AnyReader([path]) as reader:
        return {c.topic: reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages()}


def check_metadata(info):
    hashes = {t['topic_metadata']['name']: t['topic_metadata']['type_description_hash']
              for t in info['topics_with_message_count']}
    assert hashes == {'/known': STORE.hash_rihs01(STRING), '/unknown': ''}
    assert info['ros_distro'] == ros_distro() != 'rosbags'


def test_mcap_channels_carry_the_type_hash_and_the_distro_is_named(tmp_path):
    check_metadata(write(tmp_path / 'bag', 'mcap'))
    with open(tmp_path / 'bag' / 'bag.mcap', 'rb') as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        channels = {c.topic: c.metadata for c in summary.channels.values()}
        stored = [yaml.safe_load(m.metadata['serialized_metadata'])
                  for m in reader.iter_metadata() if m.name == 'rosbag2']
    assert channels['/known']['topic_type_hash'] == STORE.hash_rihs01(STRING)
    assert channels['/unknown']['topic_type_hash'] == ''
    assert all('offered_qos_profiles' in m for m in channels.values())
    assert [m['ros_distro'] for m in stored] == [ros_distro()]
    got = read_back(tmp_path / 'bag')
    assert got['/known'].data == 'a' and (got['/unknown'].x, got['/unknown'].z) == (1.0, 3.0)


def test_sqlite3_stores_an_unknown_hash_empty_and_the_distro_named(tmp_path):
    check_metadata(write(tmp_path / 'bag', 'sqlite3'))
    db = sqlite3.connect(tmp_path / 'bag' / 'bag.db3')
    topics = dict(db.execute('SELECT name, type_description_hash FROM topics'))
    definitions = dict(db.execute(
        'SELECT topic_type, type_description_hash FROM message_definitions'))
    (stored,), = db.execute('SELECT metadata FROM metadata')
    db.close()
    assert topics == {'/known': STORE.hash_rihs01(STRING), '/unknown': ''}
    assert definitions == {STRING: STORE.hash_rihs01(STRING), POINT: ''}
    assert yaml.safe_load(stored)['ros_distro'] == ros_distro()
    assert read_back(tmp_path / 'bag')['/unknown'].y == 2.0


def test_the_distro_is_taken_from_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv('ROS_DISTRO', 'kilted')
    assert write(tmp_path / 'bag', 'mcap')['ros_distro'] == 'kilted'


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_a_recovered_bag_keeps_the_channel_hashes(tmp_path, storage):
    """The recovery takes a channel's topic_type_hash and leaves an unknown one empty."""
    write(tmp_path / 'bag', 'mcap')
    recover_bag(tmp_path / 'bag', tmp_path / 'out', storage)
    check_metadata(yaml.safe_load((tmp_path / 'out' / 'metadata.yaml').read_text())
                   ['rosbag2_bagfile_information'])
    assert read_back(tmp_path / 'out')['/known'].data == 'a'
