"""Frames as tf2 reads them: a pose in its parent becomes the transform of the same frame."""
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Transform
from needle_common.conversions import pose, transform_stamped, xyz
from needle_model.so3 import matrix_from_quat
import numpy as np
from std_msgs.msg import Header


def rotation(axis, angle):
    """Rodrigues: rotation by ``angle`` about unit ``axis``."""
    a = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def test_a_tip_pose_becomes_the_transform_of_the_tip_frame_in_its_parent():
    r, p = rotation([0.3, -1.0, 0.5], 0.7), np.array([0.01, -0.02, 0.085])
    header = Header(stamp=Time(sec=12, nanosec=345), frame_id='needle_base')
    t = transform_stamped(header, 'needle_tip', pose(r, p))
    assert (t.header.frame_id, t.child_frame_id) == ('needle_base', 'needle_tip')
    assert (t.header.stamp.sec, t.header.stamp.nanosec) == (12, 345)
    np.testing.assert_allclose(xyz(t.transform.translation), p, atol=0)
    q = t.transform.rotation
    # tf2: a point x in the child frame is R x + p in the parent
    np.testing.assert_allclose(matrix_from_quat([q.x, q.y, q.z, q.w]) @ [0, 0, 0.01] + p,
                               r @ [0, 0, 0.01] + p, atol=1e-12)


def test_a_transform_is_taken_as_it_is():
    given = Transform()
    given.translation.x, given.rotation.x, given.rotation.w = 0.5, np.sin(0.2), np.cos(0.2)
    t = transform_stamped(Header(frame_id='aurora'), 'needle_base', given)
    assert t.transform == given and t.header.frame_id == 'aurora'
