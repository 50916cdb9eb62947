"""
interface_types on an install prefix written here: definitions, derived types, hashes, stamps.

AMENT_PREFIX_PATH holds only that prefix, so a type it lacks comes from rosbags' built-in
ROS 2 Jazzy store.
"""
import json
import os
import struct

from needle_bag_tools.interface_types import (
    header_stamp_ns, installed_definitions, installed_type_hash, interface_file,
    normalize_type_name, split_type_name, TypeRegistry)
import pytest
from rosbags.typesys import get_types_from_msg, get_typestore, Stores
from rosbags.typesys.base import Nodetype

SEP = '=' * 80
FILES = {
    'msg/Point2.msg': 'float64 x\nfloat64 y\n',
    'msg/Path2.msg': 'uint8 KIND=3\nPoint2[] points\nstring<=8 label\n'
                     'builtin_interfaces/Time stamp\n',
    'msg/Stamped.msg': 'std_msgs/Header header\nfloat64 x\n',
    'action/Move.action': 'float64 goal_x\nPoint2 start\n---\nbool ok\n---\nfloat64 progress\n',
    'srv/Ping.srv': 'string text\n---\nstring echo\n',
}
FLOAT64 = (Nodetype.BASE, ('float64', 0))


def write_prefix(prefix, files):
    for name, text in files.items():
        path = prefix / 'share' / 'demo_msgs' / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return prefix


@pytest.fixture
def prefix(tmp_path, monkeypatch):
    path = write_prefix(tmp_path / 'prefix', FILES)
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(path))
    return path


def rehashed(text, msgtype):
    """RIHS01 of MSGTYPE computed from the stored TEXT alone, as AnyReader checks it."""
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(text, msgtype))
    return store.hash_rihs01(msgtype)


def test_type_names():
    assert split_type_name('demo_msgs/Point2') == ('demo_msgs', 'msg', 'Point2')
    assert split_type_name(' /demo_msgs/srv/Ping_Event/ ') == ('demo_msgs', 'srv', 'Ping_Event')
    assert normalize_type_name('demo_msgs/Point2') == 'demo_msgs/msg/Point2'
    for bad in ('Point2', 'demo_msgs//Point2', 'a/b/c/d', ''):
        with pytest.raises(ValueError, match='invalid type name'):
            split_type_name(bad)


def test_definition_holds_every_nested_type_as_rosbag2_stores_it(prefix):
    registry = TypeRegistry()
    text, digest = registry.message_definition('demo_msgs/msg/Path2')
    assert text == ('uint8 KIND=3\ndemo_msgs/Point2[] points\nstring<=8 label\n'
                    'builtin_interfaces/Time stamp\n'
                    f'{SEP}\nMSG: demo_msgs/Point2\nfloat64 x\nfloat64 y\n'
                    f'{SEP}\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n')
    # builtin_interfaces/Time is in every rosbags typestore: nothing to register for it
    assert registry.sources == {'demo_msgs/msg/Path2': 'installed',
                                'demo_msgs/msg/Point2': 'installed'}
    assert digest.startswith('RIHS01_') and digest == rehashed(text, 'demo_msgs/msg/Path2')
    assert registry.warnings == []


def test_the_first_prefix_with_the_file_wins(tmp_path, prefix, monkeypatch):
    _, digest = TypeRegistry().message_definition('demo_msgs/msg/Path2')
    over = write_prefix(tmp_path / 'overlay',
                        {'msg/Point2.msg': 'float64 x\nfloat64 y\nfloat64 z\n'})
    monkeypatch.setenv('AMENT_PREFIX_PATH', f'{over}{os.pathsep}{prefix}')
    assert interface_file('demo_msgs', 'msg', 'Point2', 'msg') == (
        over / 'share' / 'demo_msgs' / 'msg' / 'Point2.msg')
    assert interface_file('demo_msgs', 'msg', 'Path2', 'msg') == (
        prefix / 'share' / 'demo_msgs' / 'msg' / 'Path2.msg')
    assert interface_file('demo_msgs', 'msg', 'Nope', 'msg') is None
    text, changed = TypeRegistry().message_definition('demo_msgs/msg/Path2')
    assert f'{SEP}\nMSG: demo_msgs/Point2\nfloat64 x\nfloat64 y\nfloat64 z\n' in text
    assert changed != digest                   # a nested type's definition is in the hash


def test_types_rosidl_derives_from_an_action(prefix):
    full = 'demo_msgs/action/Move_'
    assert installed_definitions(full + 'Goal') == {full + 'Goal': (
        [], [('goal_x', FLOAT64), ('start', (Nodetype.NAME, 'demo_msgs/msg/Point2'))])}
    assert installed_definitions(full + 'Result') == {full + 'Result': (
        [], [('ok', (Nodetype.BASE, ('bool', 0)))])}
    assert installed_definitions(full + 'FeedbackMessage') == {full + 'FeedbackMessage': (
        [], [('goal_id', (Nodetype.NAME, 'unique_identifier_msgs/msg/UUID')),
             ('feedback', (Nodetype.NAME, full + 'Feedback'))])}
    assert installed_definitions(full + 'GetResult_Response') == {full + 'GetResult_Response': (
        [], [('status', (Nodetype.BASE, ('int8', 0))),
             ('result', (Nodetype.NAME, full + 'Result'))])}
    for missing in ('demo_msgs/action/Move', full + 'Nope', 'demo_msgs/action/Other_Goal'):
        assert installed_definitions(missing) is None, missing
    text, digest = TypeRegistry().message_definition(full + 'FeedbackMessage')
    assert text == ('unique_identifier_msgs/UUID goal_id\n'
                    'demo_msgs/action/Move_Feedback feedback\n'
                    f'{SEP}\nMSG: unique_identifier_msgs/UUID\nuint8[16] uuid\n'
                    f'{SEP}\nMSG: demo_msgs/action/Move_Feedback\nfloat64 progress\n')
    assert digest == rehashed(text, full + 'FeedbackMessage')


def test_types_rosidl_derives_from_a_service(prefix):
    full = 'demo_msgs/srv/Ping_'
    assert installed_definitions(full + 'Request') == {full + 'Request': (
        [], [('text', (Nodetype.BASE, ('string', 0)))])}
    assert installed_definitions(full + 'Response') == {full + 'Response': (
        [], [('echo', (Nodetype.BASE, ('string', 0)))])}
    assert installed_definitions(full + 'Event') == {full + 'Event': ([], [
        ('info', (Nodetype.NAME, 'service_msgs/msg/ServiceEventInfo')),
        ('request', (Nodetype.SEQUENCE, ((Nodetype.NAME, full + 'Request'), 1))),
        ('response', (Nodetype.SEQUENCE, ((Nodetype.NAME, full + 'Response'), 1)))])}
    assert installed_definitions('demo_msgs/srv/Ping') is None
    assert installed_definitions(full + 'Nope') is None


def test_installed_type_hash(prefix):
    share = prefix / 'share' / 'demo_msgs'
    digest = 'RIHS01_' + 'ab' * 32
    (share / 'msg' / 'Point2.json').write_text(json.dumps({'type_hashes': [
        {'type_name': 'demo_msgs/msg/Other', 'hash_string': 'RIHS01_' + '00' * 32},
        {'type_name': 'demo_msgs/msg/Point2', 'hash_string': digest}]}))
    (share / 'action' / 'Move.json').write_text(json.dumps({'type_hashes': [
        {'type_name': 'demo_msgs/action/Move_Goal', 'hash_string': digest}]}))
    (share / 'msg' / 'Path2.json').write_text('{not json')
    assert installed_type_hash('demo_msgs/msg/Point2') == digest
    assert installed_type_hash('demo_msgs/action/Move_Goal') == digest    # the action's file
    assert installed_type_hash('demo_msgs/action/Move_Result') is None
    assert installed_type_hash('demo_msgs/msg/Path2') is None               # unreadable
    assert installed_type_hash('demo_msgs/msg/Stamped') is None             # no file


def test_header_first(prefix):
    registry = TypeRegistry()
    assert registry.header_first('demo_msgs/msg/Stamped')
    assert not registry.header_first('demo_msgs/Point2')
    assert registry.sources['std_msgs/msg/Header'] == 'rosbags'


def test_header_stamp_from_cdr_of_either_byte_order():
    little = b'\x00\x01\x00\x00' + struct.pack('<iI', 12, 500) + b'rest'
    big = b'\x00\x00\x00\x00' + struct.pack('>iI', 12, 500)
    assert header_stamp_ns(little) == header_stamp_ns(big) == 12_000_000_500
    assert header_stamp_ns(little[:11]) is None            # shorter than a stamp
