"""
Registration of the tracker frame (aurora) to needle_base, the initial tip frame (Sec. IX-B).

Targets are given in the initial tip frame (Sec. IX-B); the tracker measures
in its own frame. needle_base is taken from tip coil samples at rest: its
origin is their mean position, its z axis their mean tangent, and its roll,
which a 5-DOF coil cannot measure, comes from the rotation joint ``theta_r``
and the bevel offset ``phi0``: the y axis lies at ``phi = phi0 + theta_r``
about z from :func:`reference` (z), and x = y x z.

The bevel offset comes from an insertion without rotation (the curvature
calibration's, Sec. IX-A): the needle curves toward ``bend``, and by model
(1) the tip turns toward its -y axis, so y = -bend (:func:`bevel_offset`).
"""
from dataclasses import dataclass
import math

import numpy as np

E_X, E_Y = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])


class RegistrationError(ValueError):
    """Samples a registration cannot be taken from (too few, or the needle not at rest)."""


@dataclass(frozen=True)
class RestLimits:
    """What the samples of a registration must meet (SI units)."""

    min_samples: int = 10
    max_position_spread: float = 1e-3       # m, RMS distance from the mean position
    max_tangent_spread: float = 0.02        # rad, RMS angle from the mean tangent


@dataclass(frozen=True)
class Registration:
    """needle_base in aurora: ``rotation`` (columns: its x, y, z axes) and ``origin`` [m]."""

    rotation: np.ndarray
    origin: np.ndarray
    samples: int
    position_spread: float      # m
    tangent_spread: float       # rad
    insertion_joint: float      # m
    rotation_joint: float       # rad
    bevel_offset: float         # rad

    def point(self, p) -> np.ndarray:
        """Transform a point [m] from aurora to needle_base."""
        return self.rotation.T @ (np.asarray(p, dtype=float) - self.origin)

    def sample(self, position, tangent):
        """Transform a tip sample, position [m] and unit tangent, from aurora to needle_base."""
        return self.point(position), self.rotation.T @ np.asarray(tangent, dtype=float)


def wrap(angle: float) -> float:
    """Wrap ``angle`` to (-pi, pi]."""
    w = math.remainder(angle, 2.0 * math.pi)
    return math.pi if w <= -math.pi else w


def reference(t) -> np.ndarray:
    """
    Return the roll reference about unit vector ``t``.

    That is aurora x made normal to ``t``, or aurora y when |x . t| > 0.9.
    """
    t = np.asarray(t, dtype=float)
    e = E_X if abs(E_X @ t) <= 0.9 else E_Y
    r = e - (e @ t) * t
    return r / np.linalg.norm(r)


def _unit(v, what: str) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    n = np.linalg.norm(v)
    if not (np.isfinite(v).all() and n > 1e-9):
        raise RegistrationError(f'{what} {v} has no direction')
    return v / n


def bevel_offset(tangent, bend, theta: float) -> float:
    """
    Return the bevel offset phi0 [rad] from a calibration insertion without rotation.

    ``tangent``: the tip tangent in aurora; ``bend``: the unit direction in
    aurora toward which the needle curves (normal to the tangent); ``theta``:
    the rotation joint during that insertion [rad]. The tip y axis is -bend
    (model (1)); phi0 is its angle about the tangent from :func:`reference`,
    less ``theta``, wrapped to (-pi, pi].
    """
    z = _unit(tangent, 'tangent')
    y = -np.asarray(bend, dtype=float)
    ref = reference(z)
    return wrap(math.atan2(np.cross(z, ref) @ y, ref @ y) - theta)


def register(positions, tangents, rotation_joint: float, insertion_joint: float,
             bevel_offset: float, limits: RestLimits = RestLimits()) -> Registration:
    """
    Register needle_base from N tip samples at rest (Sec. IX-B).

    ``positions`` [m] and unit ``tangents`` (N x 3 each) are in aurora; the
    rotation [rad] and insertion [m] joints are those while the samples were
    taken; ``bevel_offset`` [rad] is phi0.

    Raises :class:`RegistrationError` naming the value when there are fewer than
    ``limits.min_samples`` samples or a spread is above its limit.
    """
    p = np.asarray(positions, dtype=float).reshape(-1, 3)
    t = np.asarray(tangents, dtype=float).reshape(-1, 3)
    n = len(p)
    if n < limits.min_samples or len(t) != n:
        raise RegistrationError(f'{n} positions and {len(t)} tangents: at least '
                                f'{limits.min_samples} samples of each needed')
    if not (np.isfinite(p).all() and np.isfinite(t).all()):
        raise RegistrationError('a sample is not finite')
    t = t / np.linalg.norm(t, axis=1, keepdims=True)
    origin = p.mean(axis=0)
    z = _unit(t.mean(axis=0), 'mean tangent')
    position_spread = float(np.sqrt(np.mean(np.sum((p - origin) ** 2, axis=1))))
    angles = np.arctan2(np.linalg.norm(np.cross(t, z), axis=1), t @ z)
    tangent_spread = float(np.sqrt(np.mean(angles ** 2)))
    if position_spread > limits.max_position_spread:
        raise RegistrationError(
            f'position spread {position_spread * 1e3:.3f} mm above the limit '
            f'{limits.max_position_spread * 1e3:.3f} mm: the needle is not at rest')
    if tangent_spread > limits.max_tangent_spread:
        raise RegistrationError(
            f'tangent spread {tangent_spread:.4f} rad above the limit '
            f'{limits.max_tangent_spread:.4f} rad: the needle is not at rest')
    phi = bevel_offset + rotation_joint
    ref = reference(z)
    y = math.cos(phi) * ref + math.sin(phi) * np.cross(z, ref)
    x = np.cross(y, z)
    return Registration(np.column_stack([x, y, z]), origin, n, position_spread, tangent_spread,
                        float(insertion_joint), float(rotation_joint), float(bevel_offset))
