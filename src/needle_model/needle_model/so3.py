"""
Rotation helpers on SO(3): hat/vee, exponential, logarithm, quaternions.

All functions broadcast over leading dimensions: vectors are ``(..., 3)``,
matrices ``(..., 3, 3)``. Quaternions are ``(x, y, z, w)``, the order of
``geometry_msgs/Quaternion``.

Each formula is written once on components (:func:`rodrigues`, Shepperd's rows):
a single vector, matrix or quaternion (the nodes' latency path) evaluates it on
Python floats, two or three numpy calls instead of twenty to forty, each of which
costs several times more after the process slept (its caches cold), as the
nodes do between messages; a batch evaluates it on arrays (:func:`components`,
:func:`stacked`). The tests check both against each other.
"""
import math

import numpy as np

_SMALL = 1e-6


def hat(w):
    """
    Return the skew-symmetric matrix of ``w``.

    ``hat(w) @ v == cross(w, v)``.
    """
    w = np.asarray(w, dtype=float)
    if w.shape == (3,):
        x, y, z = w.tolist()
        return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    out = np.zeros(w.shape[:-1] + (3, 3))
    out[..., 0, 1] = -w[..., 2]
    out[..., 0, 2] = w[..., 1]
    out[..., 1, 0] = w[..., 2]
    out[..., 1, 2] = -w[..., 0]
    out[..., 2, 0] = -w[..., 1]
    out[..., 2, 1] = w[..., 0]
    return out


def vee(m):
    """Inverse of :func:`hat` (takes the skew part of ``m``)."""
    m = np.asarray(m, dtype=float)
    return 0.5 * np.stack([m[..., 2, 1] - m[..., 1, 2],
                           m[..., 0, 2] - m[..., 2, 0],
                           m[..., 1, 0] - m[..., 0, 1]], axis=-1)


def exp_coefficients(theta):
    """
    Coefficients a = sin(t)/t, b = (1-cos t)/t^2, c = (t-sin t)/t^3.

    Taylor series below a small angle, so that the Rodrigues and SE(3)
    formulas stay exact to double precision at every angle.
    """
    theta = np.asarray(theta, dtype=float)
    small = np.abs(theta) < _SMALL
    t = np.where(small, 1.0, theta)
    t2 = theta * theta
    a = np.where(small, 1.0 - t2 / 6.0, np.sin(t) / t)
    b = np.where(small, 0.5 - t2 / 24.0, (1.0 - np.cos(t)) / (t * t))
    c = np.where(small, 1.0 / 6.0 - t2 / 120.0, (t - np.sin(t)) / (t * t * t))
    return a, b, c


def exp_coefficients_of(theta: float):
    """:func:`exp_coefficients` of one angle, as floats (NaN for a non-finite one, as there)."""
    if not math.isfinite(theta):
        return math.nan, math.nan, math.nan
    if abs(theta) < _SMALL:
        t2 = theta * theta
        return 1.0 - t2 / 6.0, 0.5 - t2 / 24.0, 1.0 / 6.0 - t2 / 120.0
    s = math.sin(theta)
    return (s / theta, (1.0 - math.cos(theta)) / (theta * theta),
            (theta - s) / (theta * theta * theta))


def components(v, depth: int):
    """
    Return the entries of ``v`` over its last ``depth`` axes as nested lists.

    Floats for one vector (``depth`` 1) or matrix (2), arrays over the batch when ``v`` has more
    dimensions.
    """
    if v.ndim == depth:
        return v.tolist()
    moved = np.moveaxis(v, tuple(range(-depth, 0)), tuple(range(depth)))
    return [list(row) for row in moved] if depth == 2 else list(moved)


def stacked(nested, depth: int):
    """
    Nested lists (``depth`` levels) of floats or of arrays as one array, the lists' axes last.

    The inverse of :func:`components`.
    """
    m = np.array(nested)
    return m if m.ndim == depth else np.moveaxis(m, tuple(range(depth)), tuple(range(-depth, 0)))


def rodrigues(x, y, z, a, b):
    """``I + a hat(phi) + b hat(phi)^2`` for ``phi = (x, y, z)``, as nested lists."""
    return [[1.0 - b * (y * y + z * z), b * x * y - a * z, b * x * z + a * y],
            [b * x * y + a * z, 1.0 - b * (x * x + z * z), b * y * z - a * x],
            [b * x * z - a * y, b * y * z + a * x, 1.0 - b * (x * x + y * y)]]


def exp_so3(phi):
    """Rodrigues' formula: rotation matrix of the rotation vector ``phi``."""
    phi = np.asarray(phi, dtype=float)
    x, y, z = components(phi, 1)
    if phi.ndim == 1:
        a, b, _ = exp_coefficients_of(math.sqrt(x * x + y * y + z * z))
    else:
        a, b, _ = exp_coefficients(np.sqrt(x * x + y * y + z * z))
    return stacked(rodrigues(x, y, z, a, b), 2)


def quat_from_matrix(r):
    """Return the unit quaternion (x, y, z, w), w >= 0, of ``r`` (Shepperd's method)."""
    r = np.asarray(r, dtype=float)
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = components(r, 2)
    tr = r00 + r11 + r22
    # rows[i][j] = 4 q_i q_j for (x, y, z, w), from the entries of r
    rows = ((1.0 + 2.0 * r00 - tr, r01 + r10, r02 + r20, r21 - r12),
            (r01 + r10, 1.0 + 2.0 * r11 - tr, r12 + r21, r02 - r20),
            (r02 + r20, r12 + r21, 1.0 + 2.0 * r22 - tr, r10 - r01),
            (r21 - r12, r02 - r20, r10 - r01, 1.0 + tr))
    # the row of the largest 4 q_i^2 is the best conditioned: q = rows[i] / (4 |q_i|) up to sign
    if r.ndim == 2:
        q = rows[max(range(4), key=lambda i: rows[i][i])]
        scale = 1.0 / math.sqrt(sum(v * v for v in q))
        return np.array([v * (-scale if q[3] < 0 else scale) for v in q])
    k = stacked(rows, 2)
    i = np.argmax(np.diagonal(k, axis1=-2, axis2=-1), axis=-1)
    q = np.take_along_axis(k, i[..., None, None], -2)[..., 0, :]
    q = q * np.where(q[..., 3] < 0, -1.0, 1.0)[..., None]
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def log_so3(r):
    """Rotation vector of the rotation matrix ``r`` (angle in [0, pi])."""
    q = quat_from_matrix(r)
    s = np.linalg.norm(q[..., :3], axis=-1)
    half = np.arctan2(s, q[..., 3])
    a, _, _ = exp_coefficients(half)
    return q[..., :3] / (0.5 * a[..., None])


def matrix_from_quat(q):
    """Rotation matrix of the quaternion (x, y, z, w); normalises ``q``."""
    q = np.asarray(q, dtype=float)
    x, y, z, w = components(q, 1)
    n2 = x * x + y * y + z * z + w * w
    if q.ndim == 1 and not n2 > 0.0:
        return np.full((3, 3), np.nan)      # zero or NaN: no rotation, as a batch gives (0 / 0)
    return stacked(rodrigues(x, y, z, 2.0 * w / n2, 2.0 / n2), 2)


def rot_z(angle):
    """Rotation about z by ``angle`` (the needle's axial rotation)."""
    return exp_so3(np.stack([np.zeros_like(angle), np.zeros_like(angle),
                             np.asarray(angle, dtype=float)], axis=-1))
