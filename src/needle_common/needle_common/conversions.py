"""Conversions between ROS messages and numpy (SI units, REP 103)."""
import math

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, Quaternion, Transform, TransformStamped, Vector3
from needle_model.so3 import matrix_from_quat, quat_from_matrix
import numpy as np


def stamp_to_sec(stamp: Time) -> float:
    """Return a message stamp in seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def sec_to_stamp(t: float) -> Time:
    """Seconds to a message stamp."""
    sec = math.floor(t)
    return Time(sec=sec, nanosec=min(int(round((t - sec) * 1e9)), 999_999_999))


def xyz(msg) -> np.ndarray:
    """Return a Point or Vector3 as a numpy 3-vector."""
    return np.array([msg.x, msg.y, msg.z], dtype=float)


def point(v) -> Point:
    """Return a numpy 3-vector as a Point."""
    return Point(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def vector3(v) -> Vector3:
    """Return a numpy 3-vector as a Vector3."""
    return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def pose(r, p) -> Pose:
    """Return a tip frame (R, p) as a Pose."""
    q = quat_from_matrix(r)
    return Pose(position=point(p),
                orientation=Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])))


def frame(msg: Pose):
    """Return a Pose as a tip frame: (R, p)."""
    o = msg.orientation
    return matrix_from_quat([o.x, o.y, o.z, o.w]), xyz(msg.position)


def transform(msg: Pose) -> Transform:
    """Return a Pose (a child frame in its parent) as the Transform of the same frame."""
    p = msg.position
    return Transform(translation=Vector3(x=p.x, y=p.y, z=p.z), rotation=msg.orientation)


def transform_stamped(header, child_frame_id: str, msg) -> TransformStamped:
    """
    Return frame ``child_frame_id`` at pose ``msg`` (Pose or Transform) in ``header.frame_id``.

    The stamp and the parent frame are the header's, as tf2 reads them.
    """
    t = TransformStamped(child_frame_id=child_frame_id,
                         transform=transform(msg) if isinstance(msg, Pose) else msg)
    t.header.stamp, t.header.frame_id = header.stamp, header.frame_id
    return t
