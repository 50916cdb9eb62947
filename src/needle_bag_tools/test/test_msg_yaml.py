"""
msg_yaml on the field kinds of rosidl Python messages: numpy values, array.array, lists, bytes.

What echo prints for them, with and without --no-arr, --flow-style and --field.
"""
from geometry_msgs.msg import Pose, PoseArray, Vector3
from needle_bag_tools.msg_yaml import get_field, message_to_dict, message_to_yaml, to_yaml
import pytest
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Byte


def test_numpy_values_become_plain_numbers():
    imu = Imu()
    imu.orientation_covariance[0] = 0.5            # float64[9]: a numpy array
    data = message_to_dict(imu)
    assert data['orientation_covariance'] == [0.5] + [0.0] * 8
    assert {type(v) for v in data['orientation_covariance']} == {float}     # not numpy.float64
    assert 'orientation_covariance:\n- 0.5\n- 0.0\n' in message_to_yaml(imu)


def test_no_arr_names_each_kind_of_array():
    js = JointState(name=['insertion', 'rotation'], position=[0.01, -1.5])
    assert message_to_yaml(js, no_arr=True).endswith(
        "name: '<sequence type: str, length: 2>'\n"         # a list
        "position: '<array type: d[2]>'\n"                  # an array.array
        "velocity: '<array type: d[0]>'\n"
        "effort: '<array type: d[0]>'\n")
    assert message_to_dict(JointState(), no_arr=True)['name'] == '<sequence type: ?, length: 0>'
    assert (message_to_dict(Imu(), no_arr=True)['orientation_covariance']
            == '<array type: float64, shape: (9,)>')


def test_sequences_are_truncated_with_a_marker():
    js = JointState(name=['a', 'b', 'c', 'd'], position=[1.0, 2.0, 3.0])
    data = message_to_dict(js, truncate_length=2)
    assert data['name'] == ['a', 'b', '...'] and data['position'] == [1.0, 2.0, '...']
    assert message_to_dict(js, truncate_length=3)['position'] == [1.0, 2.0, 3.0]


def test_byte_fields_print_as_characters():
    assert message_to_yaml(Byte(data=b'A')) == 'data: A\n'


def test_flow_style():
    assert to_yaml(Vector3(x=1.0, y=2.0, z=-3.5), flow_style=True) == '{x: 1.0, y: 2.0, z: -3.5}\n'


def test_only_messages_are_messages():
    with pytest.raises(TypeError, match='not a ROS message: int'):
        message_to_yaml(3)
    with pytest.raises(TypeError, match='not a ROS message'):
        message_to_yaml(Vector3)                   # the class, not a message


def test_fields_of_messages_in_a_list():
    msg = PoseArray(poses=[Pose(), Pose()])
    msg.poses[1].position.x = 0.5
    assert get_field(msg, 'poses.1.position.x') == 0.5
    assert get_field(msg, 'poses.-1') is msg.poses[1]
    assert get_field(msg, '') is msg
    with pytest.raises(ValueError, match=r'index 2 out of range \(length 2\)'):
        get_field(msg, 'poses.2')
    with pytest.raises(ValueError, match="'poses' is a list, it has no field 'x'"):
        get_field(msg, 'poses.x')
    with pytest.raises(ValueError, match="Pose at poses.0 has no field 'place'"):
        get_field(msg, 'poses.0.place')
