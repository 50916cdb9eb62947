"""
The 5-DOF tracker sample and its residual against a tip pose.

The residual is 5-D: the position difference in needle_base [m], and the tilt
taking the estimated tangent (tip z axis) onto the measured one, as the x and
y components of a rotation vector in the tip frame [rad].  Its z component is
zero by construction, so the filter never sees roll directly.  To first order
the residual is ``JACOBIAN @ x`` with ``x`` the error state (error_state.py).
"""
from dataclasses import dataclass
import math

import numpy as np

JACOBIAN = np.zeros((5, 6))
JACOBIAN[0:3, 0:3] = np.eye(3)
JACOBIAN[3, 3] = 1.0
JACOBIAN[4, 4] = 1.0


@dataclass(frozen=True)
class TrackerSample:
    stamp: float            # s
    position: np.ndarray    # (3,) m, needle_base
    tangent: np.ndarray     # (3,) tip z axis in needle_base (normalised here)
    visible: bool = True    # the tracker's own validity flag

    def usable(self):
        """
        Visible, finite, and with a non-zero tangent.

        Checked on floats: on the latency path, a handful of numpy calls cost more than the check.
        """
        values = [*np.ravel(self.position), *np.ravel(self.tangent)]
        return (self.visible and len(values) == 6 and all(map(math.isfinite, values))
                and any(values[3:]))


def tilt(r, tangent):
    """Rotation vector (x, y in the tip frame of ``r``) taking ``r``'s z axis to ``tangent``."""
    a = r.T @ (np.asarray(tangent, dtype=float) / np.linalg.norm(tangent))
    s = np.hypot(a[0], a[1])
    if s == 0.0:
        return np.zeros(2) if a[2] > 0 else np.array([np.pi, 0.0])
    return np.arctan2(s, a[2]) / s * np.array([-a[1], a[0]])


def residual(r, p, sample):
    """5-D residual of ``sample`` against the pose ``(r, p)``."""
    return np.concatenate([np.asarray(sample.position, dtype=float) - p, tilt(r, sample.tangent)])
