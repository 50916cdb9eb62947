"""
What the Aurora reports of a coil: its pose in the field generator's frame ``aurora``.

:class:`FieldGenerator` puts the frame ``aurora`` at ``position`` [m] in
needle_base, turned by roll-pitch-yaw ``rpy`` [rad]: R = Rz(yaw) Ry(pitch)
Rx(roll) (URDF's convention), whose columns are aurora's axes in needle_base,
so a point p of needle_base is R^T (p - position) in aurora.

A 5-DOF coil is reported as a position [mm] and a quaternion (q0, qx, qy, qz)
whose local ``coil_axis`` is the coil's axis (which local axis the Aurora
uses is unconfirmed, hence the choice). The roll about that axis carries no
information (the sixth DOF jumps: PlusLib PR #278), so it is drawn anew for
every reading from a seeded generator: nothing downstream may use it.

The measurement (frame times, noise, dropouts, outliers) stays
:class:`aurora_tracker.AuroraTracker`'s: :meth:`FieldGenerator.sample_reading`
turns its :class:`~aurora_tracker.Sample` of the tip, measured on the true
pose (R, p) in needle_base, into the :class:`CoilReading` the emulator is fed;
:meth:`FieldGenerator.reading` does the same for any coil (the target's).
"""
import math

from needle_model.so3 import exp_so3, quat_from_matrix
import numpy as np

from .aurora_emulator import CoilReading
from .aurora_tracker import Sample

COIL_AXES = {'x': np.array([1.0, 0.0, 0.0]), 'y': np.array([0.0, 1.0, 0.0]),
             'z': np.array([0.0, 0.0, 1.0])}
DEFAULT_POSITION = (0.10, -0.15, 0.10)    # m, some 0.2 m from needle_base's origin
DEFAULT_RPY = (0.4, -0.3, 2.0)            # rad


def rpy_matrix(rpy) -> np.ndarray:
    """Return Rz(yaw) Ry(pitch) Rx(roll) of ``rpy`` = (roll, pitch, yaw) [rad]."""
    roll, pitch, yaw = rpy
    return exp_so3([0.0, 0.0, yaw]) @ exp_so3([0.0, pitch, 0.0]) @ exp_so3([roll, 0.0, 0.0])


def _turning(a, b) -> np.ndarray:
    """Return the smallest rotation taking the unit vector ``a`` (a basis axis) to ``b``."""
    v, c = np.cross(a, b), float(a @ b)
    s = float(np.linalg.norm(v))
    if s < 1e-12:       # parallel or opposite: half a turn about another basis axis
        return np.eye(3) if c > 0 else exp_so3(math.pi * np.roll(a, 1))
    return exp_so3(v * (math.atan2(s, c) / s))


class FieldGenerator:
    """The Aurora's frame relative to needle_base and its readings of 5-DOF coils."""

    def __init__(self, position=DEFAULT_POSITION, rpy=DEFAULT_RPY, coil_axis: str = 'z',
                 seed: int = 1):
        """Frame ``aurora`` at ``position`` [m] turned by ``rpy`` [rad]; ``seed`` of the roll."""
        if coil_axis not in COIL_AXES:
            raise ValueError(f"coil axis must be one of {', '.join(COIL_AXES)}, not {coil_axis!r}")
        self.rotation = rpy_matrix(rpy)
        self.position = np.asarray(position, dtype=float)
        self.coil_axis = COIL_AXES[coil_axis]
        self.rng = np.random.default_rng(seed)

    def needle_base(self):
        """Return (R, p [m]) of needle_base in aurora: the truth a registration estimates."""
        return self.rotation.T, -self.rotation.T @ self.position

    def reading(self, position, axis, visible: bool, rms_error: float) -> CoilReading:
        """Read a coil at ``position`` [m] with ``axis`` (needle_base); ``rms_error`` [m]."""
        if not visible:
            return CoilReading(visible=False)
        p = 1e3 * (self.rotation.T @ (np.asarray(position, dtype=float) - self.position))
        a = self.rotation.T @ np.asarray(axis, dtype=float)
        roll = exp_so3(self.coil_axis * self.rng.uniform(-math.pi, math.pi))
        q = quat_from_matrix(_turning(self.coil_axis, a / np.linalg.norm(a)) @ roll)
        return CoilReading(True, tuple(q[[3, 0, 1, 2]].tolist()), tuple(p.tolist()),
                           1e3 * rms_error)

    def sample_reading(self, sample: Sample) -> CoilReading:
        """Read the tip coil of an :class:`AuroraTracker` sample (its tangent is the coil axis)."""
        return self.reading(sample.position, sample.tangent, sample.visible, sample.rms_error)
