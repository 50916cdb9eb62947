"""
The type definitions the recorder puts in a bag are complete and correct.

For every project interface on a topic (messages and the types rosidl derives from the action)
and the standard types of the graph: the RIHS01 hash equals the one rosidl installed,
the stored ros2msg text parses with both readers' parsers, and a message rclpy
serialises decodes with it.
"""
import json
import random

from mcap_ros2._dynamic import generate_dynamic
from needle_bag_tools.interface_types import (
    header_stamp_ns, import_message_class, installed_type_hash, interface_file,
    normalize_type_name, TypeRegistry, UnknownType)
import pytest
from rclpy.serialization import serialize_message
from rosbags.typesys import get_types_from_msg, get_typestore, Stores

PKG = 'needle_steering_msgs'


def project_types():
    """Every type named in the installed needle_steering_msgs type-description files."""
    names = set()
    # share/needle_steering_msgs
    share = interface_file(PKG, 'msg', 'TipState', 'json').parents[1]
    for path in sorted(share.glob('*/*.json')):
        for entry in json.loads(path.read_text())['type_hashes']:
            name = entry['type_name']
            pkg, kind, base = name.split('/')
            if pkg != PKG or (kind == 'action'
                              and ('_' not in base or base.endswith(('_SendGoal', '_GetResult')))):
                continue            # the action / service "types" themselves are not messages
            if kind == 'srv':
                continue            # services, without introspection: never on a topic
            names.add(name)
    return sorted(names)


STANDARD = ['sensor_msgs/msg/JointState', 'geometry_msgs/msg/PointStamped',
            'diagnostic_msgs/msg/DiagnosticArray',
            'action_msgs/msg/GoalStatusArray', 'rcl_interfaces/msg/Log',
            'service_msgs/msg/ServiceEventInfo', 'tf2_msgs/msg/TFMessage',
            'visualization_msgs/msg/MarkerArray']
TYPES = project_types() + STANDARD


def test_the_project_types_are_all_there():
    expected = {f'{PKG}/msg/{m}' for m in ('TipState', 'TrackerSample', 'NeedleCommand',
                                           'ControllerStatus', 'TrajectoryPoint')}
    expected |= {f'{PKG}/action/Steer_{p}'
                 for p in ('Goal', 'Result', 'Feedback', 'FeedbackMessage', 'SendGoal_Request',
                           'SendGoal_Response', 'GetResult_Request', 'GetResult_Response')}
    assert expected <= set(TYPES)


@pytest.mark.parametrize('msgtype', TYPES)
def test_hash_matches_rosidl(msgtype):
    registry = TypeRegistry()
    _, digest = registry.message_definition(msgtype)
    assert digest == installed_type_hash(msgtype) and digest.startswith('RIHS01_')
    # the definitions come from the installed files, not a built-in guess
    assert all(source == 'installed' for source in registry.sources.values())
    if '/msg/' in msgtype and msgtype != 'service_msgs/msg/ServiceEventInfo':
        # rosbags computes the same hash from the registered fields ('char' fields excepted:
        # rosbags hashes them differently from rosidl, hence the installed hash is used)
        assert registry.store.hash_rihs01(msgtype) == digest


@pytest.mark.parametrize('msgtype', ['tf2_msgs/msg/TFMessage', 'tf2_msgs/msg/TF2Error'])
def test_tf2_hashes_in_our_bags_are_jazzys(msgtype):
    # where the system has no tf2_msgs the workspace builds src/tf2_msgs: its definitions,
    # as installed and as the recorder writes them, must hash as ROS 2 Jazzy's do
    registry = TypeRegistry()
    _, digest = registry.message_definition(msgtype)
    assert registry.sources[msgtype] == 'installed'
    jazzy = get_typestore(Stores.ROS2_JAZZY).hash_rihs01(msgtype)
    assert digest == jazzy and installed_type_hash(msgtype) == jazzy


def fill(msg, rng):
    """Non-default values in every field rclpy can take them."""
    for name, kind in msg.get_fields_and_field_types().items():
        value = getattr(msg, name)
        if hasattr(value, 'get_fields_and_field_types'):
            fill(value, rng)
        elif kind in ('double', 'float'):
            setattr(msg, name, round(rng.uniform(-1, 1), 3))
        elif kind == 'boolean':
            setattr(msg, name, True)
        elif kind in ('int8', 'uint8', 'int16', 'uint16', 'int32', 'uint32', 'int64', 'uint64',
                      'octet'):
            setattr(msg, name,
                    rng.randint(1, 100) if kind != 'octet' else bytes([rng.randint(1, 100)]))
        elif kind == 'string':
            setattr(msg, name, f'text {rng.randint(0, 999)}')
        elif kind.startswith(('double[', 'float[')):
            setattr(msg, name, [round(rng.uniform(-1, 1), 3) for _ in range(len(value))])
        elif kind.startswith('uint8[') or kind.startswith('char['):
            setattr(msg, name, [rng.randint(1, 100) for _ in range(len(value))])
    return msg


def plain(template, value):
    """
    Return VALUE (a reader's object) as plain data.

    Walking the fields of TEMPLATE (an rclpy message).
    """
    if hasattr(type(template), 'get_fields_and_field_types'):
        return {k: plain(getattr(template, k), getattr(value, k))
                for k in type(template).get_fields_and_field_types()}
    if isinstance(template, bytes):
        return list(template if isinstance(value, bytes) else [value])
    if hasattr(template, '__len__') and not isinstance(template, str):
        return [plain(t, v) for t, v in zip(list(template), list(value))] + ['len', len(value)]
    return value.item() if hasattr(value, 'item') else value


DECODED = project_types() + ['sensor_msgs/msg/JointState', 'tf2_msgs/msg/TFMessage']


@pytest.mark.parametrize('msgtype', DECODED)
def test_stored_definition_decodes_rclpy_messages_with_both_readers(msgtype):
    text, _ = TypeRegistry().message_definition(msgtype)
    cls = import_message_class(msgtype)
    msg = fill(cls(), random.Random(msgtype))
    raw = serialize_message(msg)
    # mcap-ros2-support: its own parser of the stored text, its own CDR decoder. Its vendored
    # rosidl_adapter refuses type names with '_' (the types rosidl derives from an action,
    # e.g. Steer_FeedbackMessage, which nests Steer_Feedback): those only rosbags reads.
    names = [msgtype] + [line[5:] for line in text.splitlines() if line.startswith('MSG: ')]
    if not any('_' in name.split('/')[-1] for name in names):
        decoders = generate_dynamic(msgtype, text)
        assert plain(msg, decoders[msgtype](raw)) == plain(msg, msg)
    # rosbags: the stored text alone (an empty typestore) defines everything needed
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(text, msgtype))
    assert plain(msg, _rosbags_decode(store, raw, msgtype)) == plain(msg, msg)


def _rosbags_decode(store, raw, msgtype):
    """
    Decode with rosbags, which insists on the exact CDR size.

    rclpy.serialize_message may append bytes, so try the lengths down from the full one until
    rosbags accepts one.
    """
    for end in range(len(raw), 3, -1):
        try:
            return store.deserialize_cdr(raw[:end], msgtype)
        except Exception:
            continue
    raise AssertionError(f'rosbags cannot decode {msgtype}')


def test_import_message_class():
    from needle_steering_msgs.action import Steer
    from sensor_msgs.msg import JointState
    assert import_message_class('sensor_msgs/JointState') is JointState
    assert (import_message_class('needle_steering_msgs/action/Steer_FeedbackMessage')
            is Steer.Impl.FeedbackMessage)
    assert import_message_class('needle_steering_msgs/action/Steer_Goal') is Steer.Goal
    assert import_message_class('needle_steering_msgs/action/Steer_SendGoal_Request') is \
        Steer.Impl.SendGoalService.Request
    with pytest.raises(UnknownType):
        import_message_class('needle_steering_msgs/msg/NoSuchThing')
    with pytest.raises(UnknownType):
        import_message_class('no_such_pkg/msg/X')
    with pytest.raises(UnknownType):
        TypeRegistry().ensure('no_such_pkg/msg/X')
    assert normalize_type_name('std_msgs/String') == 'std_msgs/msg/String'


def test_header_stamp_from_cdr():
    from needle_steering_msgs.msg import TrackerSample
    msg = TrackerSample(frame_number=3)
    msg.header.stamp.sec, msg.header.stamp.nanosec = 1_700_000_000, 123_456_789
    assert header_stamp_ns(serialize_message(msg)) == 1_700_000_000_123_456_789
    registry = TypeRegistry()
    assert registry.header_first('needle_steering_msgs/msg/TrackerSample')
    assert not registry.header_first('needle_steering_msgs/msg/TrajectoryPoint')


def test_action_feedback_definition_passes_anyreader_hash_check(tmp_path):
    """A recorded action feedback topic (hidden, with --include-hidden-topics) reads back."""
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import StoragePlugin, Writer
    msgtype = 'needle_steering_msgs/action/Steer_FeedbackMessage'
    text, digest = TypeRegistry().message_definition(msgtype)
    msg = import_message_class(msgtype)()
    msg.feedback.error_norm, msg.goal_id.uuid[0] = 0.25, 7
    with Writer(tmp_path / 'bag', version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection('/controller/steer/_action/feedback', msgtype, msgdef=text,
                                     rihs01=digest)
        writer.write(conn, 1, serialize_message(msg))
    with AnyReader([tmp_path / 'bag']) as reader:    # re-derives the hash from the stored text
        (conn, _, raw), = list(reader.messages())
        got = _rosbags_decode(reader.typestore, bytes(raw), conn.msgtype)
    assert conn.msgtype == msgtype and got.feedback.error_norm == 0.25 and got.goal_id.uuid[0] == 7


def test_hash_follows_the_stored_definition_when_the_install_disagrees(tmp_path, monkeypatch):
    """A .msg edited (or rebuilt) under a running recorder: text and hash must still agree."""
    share = tmp_path / 'share' / 'fake_msgs' / 'msg'
    share.mkdir(parents=True)
    (share / 'Probe.msg').write_text('float64 x\nfloat64 y_added_later\n')
    stale = 'RIHS01_' + '1' * 64
    (share / 'Probe.json').write_text(json.dumps(
        {'type_hashes': [{'type_name': 'fake_msgs/msg/Probe', 'hash_string': stale}]}))
    monkeypatch.setenv('AMENT_PREFIX_PATH',
                       f"{tmp_path}:{__import__('os').environ['AMENT_PREFIX_PATH']}")
    registry = TypeRegistry()
    text, digest = registry.message_definition('fake_msgs/msg/Probe')
    assert text == 'float64 x\nfloat64 y_added_later\n'
    assert digest == registry.store.hash_rihs01('fake_msgs/msg/Probe') != stale
    assert registry.warnings and 'disagree' in registry.warnings[0]
    # a type with 'char' fields keeps rosidl's hash (rosbags would compute another one)
    _, digest = registry.message_definition('service_msgs/msg/ServiceEventInfo')
    assert digest == installed_type_hash('service_msgs/msg/ServiceEventInfo')


def test_a_missing_nested_definition_registers_nothing(tmp_path, monkeypatch):
    share = tmp_path / 'share' / 'fake_msgs' / 'msg'
    share.mkdir(parents=True)
    (share / 'Outer.msg').write_text('fake_msgs/Missing inner\nfloat64 x\n')
    monkeypatch.setenv('AMENT_PREFIX_PATH',
                       f"{tmp_path}:{__import__('os').environ['AMENT_PREFIX_PATH']}")
    registry = TypeRegistry()
    for _ in range(2):                       # the second try fails the same way
        with pytest.raises(UnknownType, match='fake_msgs/msg/Missing'):
            registry.message_definition('fake_msgs/msg/Outer')
    assert 'fake_msgs/msg/Outer' not in registry.store.fielddefs
    assert registry.message_definition('std_msgs/msg/Header')[0].startswith(
        'builtin_interfaces/Time stamp\n')
