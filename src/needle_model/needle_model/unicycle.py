"""
The nonholonomic unicycle model of a bevel-tipped needle, eq. (1)-(3), (7)-(9).

The tip frame g = (R, p) moves with body twist ``v = [0, 0, u1]`` and
``w = [k u1, 0, u2]`` (eq. 1): insertion velocity u1 [m/s] along the tip z
axis, axial rotation velocity u2 [rad/s] about it, curvature k [1/m] bending
the path towards the tip's -y axis. Over an interval of constant inputs the
motion is the SE(3) exponential of that twist, which is the paper's closed
form (7)-(9) written without its 1/q singularity at q = 0.

Every function broadcasts over leading dimensions, so a batch of needles
(the Section VI study) propagates in one call; one needle with scalar inputs
(the estimator's latency path) evaluates the same formula on floats (so3.py).
"""
import math

import numpy as np

from .so3 import exp_coefficients, exp_coefficients_of, rodrigues, stacked


def body_twist(u1, u2, k):
    """Angular and linear body velocity ``(w, v)`` of model (1)."""
    u1, u2, k = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (u1, u2, k)))
    zero = np.zeros_like(u1)
    w = np.stack([k * u1, zero, u2], axis=-1)
    v = np.stack([zero, zero, u1], axis=-1)
    return w, v


def relative_motion(u1, u2, k, t):
    """
    ``(R*, p*)`` of eq. (8): the motion from g = I over ``t`` seconds.

    With ``phi = (k u1 t, 0, u2 t)`` and ``rho = (0, 0, u1 t)``: ``R* = exp(hat(phi))`` and
    ``p* = rho + b hat(phi) rho + c hat(phi)^2 rho``; on floats for one needle (scalar inputs).
    """
    if np.ndim(u1) == np.ndim(u2) == np.ndim(k) == np.ndim(t) == 0:
        u1, u2, k, t = float(u1), float(u2), float(k), float(t)
        x, z, s = k * u1 * t, u2 * t, u1 * t
        a, b, c = exp_coefficients_of(math.sqrt(x * x + z * z))
    else:
        u1, u2, k, t = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (u1, u2, k, t)))
        x, z, s = k * u1 * t, u2 * t, u1 * t
        a, b, c = exp_coefficients(np.sqrt(x * x + z * z))
    return stacked(rodrigues(x, 0.0, z, a, b), 2), stacked([c * x * z * s, -b * x * s,
                                                            s - c * x * x * s], 1)


def propagate(r, p, u1, u2, k, t):
    """
    Tip frame after ``t`` seconds of constant inputs, eq. (7).

    ``R(t) = R(0) R*``, ``p(t) = R(0) p* + p(0)``.
    """
    r_star, p_star = relative_motion(u1, u2, k, t)
    r = np.asarray(r, dtype=float)
    if r.ndim == p_star.ndim + 1 == 2:
        return r @ r_star, r @ p_star + p
    return r @ r_star, (r @ p_star[..., None])[..., 0] + p


def tip_error(r, p, p_d):
    """Target error in the tip frame, eq. (2): ``e = R^T (p_d - p)``."""
    d = np.asarray(p_d, dtype=float) - np.asarray(p, dtype=float)
    return (np.swapaxes(np.asarray(r, dtype=float), -1, -2) @ d[..., None])[..., 0]


def error_rate(e, u1, u2, k):
    """Error dynamics, eq. (3): ``de/dt = -hat(w) e - v``."""
    w, v = body_twist(u1, u2, k)
    return -np.cross(w, e) - v


def propagate_error(e, u1, u2, k, t):
    """Error after ``t`` seconds of constant inputs, eq. (7): ``R*^T (e - p*)``."""
    r_star, p_star = relative_motion(u1, u2, k, t)
    return (np.swapaxes(r_star, -1, -2) @ (np.asarray(e, dtype=float) - p_star)[..., None])[..., 0]


def error_coefficients(e, u1, u2, k):
    """
    ``(q, a, b, c, d)`` of eq. (10): ``e(t) = a sin(qt) + b cos(qt) + c t + d``.

    The Appendix's coefficients for constant inputs from error ``e`` at t = 0,
    with q of eq. (9). Cheap to evaluate at many times (event location in the
    Section VI study); requires q > 0, i.e. not u1 = u2 = 0.
    """
    e = np.asarray(e, dtype=float)
    u1, u2, k = (np.asarray(x, dtype=float)[..., None] for x in (u1, u2, k))
    q = np.sqrt(k * k * u1 * u1 + u2 * u2)
    ex, ey, ez = e[..., 0:1], e[..., 1:2], e[..., 2:3]
    ku1 = k * u1
    zero = np.zeros(np.broadcast_shapes(e.shape[:-1] + (1,), q.shape))
    a = np.concatenate(np.broadcast_arrays(
        ey * u2 / q + ku1 * u1 * u2 / q ** 3, (ez * ku1 - ex * u2) / q,
        -ey * ku1 / q - ku1 * ku1 * u1 / q ** 3), axis=-1)
    b = np.concatenate(np.broadcast_arrays(
        (ex * u2 - ez * ku1) * u2 / q ** 2, ey + ku1 * u1 / q ** 2,
        (ez * ku1 - ex * u2) * ku1 / q ** 2), axis=-1)
    c = np.concatenate(np.broadcast_arrays(
        -ku1 * u1 * u2 / q ** 2, zero, -u1 * u2 * u2 / q ** 2), axis=-1)
    d = np.concatenate(np.broadcast_arrays(
        (ez * ku1 - ex * u2) * u2 / q ** 2 + ex, -ku1 * u1 / q ** 2,
        (ex * ku1 * u2 + ez * u2 * u2) / q ** 2), axis=-1)
    return q[..., 0], a, b, c, d
