"""
Noise parameters of the tip filter: process (model 1) and tracker.

Process noise is a random walk of the tip pose, in the tip frame, that grows
with the motion that causes it plus a small floor per second (tissue motion,
drift).  While inserting, the tissue tilts the tip (all three axes) and the
tip slips along its own axis; lateral position changes only through the tilt,
as the nonholonomic model says.  While rotating, torsional lag walks the roll.
The variances over a step follow from its insertion ``ds`` [m], axial rotation
``dtheta`` [rad] and duration ``dt`` [s]; they add up over steps, so the
covariance grown does not depend on how a motion is cut into steps.  The
default orientation walk, 0.02 rad/sqrt(m), is about the drift of a 1 %
curvature error over an 85 mm insertion.

The optional states walk too: the windup (windup.py) with the base rotation
(the friction is not the same everywhere), the
curvature k with the insertion (tissue layers bend the needle more or less).
"""
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ProcessNoise:
    insertion_slip: float = 1e-3       # m / sqrt(m): position walk along tip z per insertion
    insertion_angle: float = 0.02      # rad / sqrt(m): orientation walk per insertion, each axis
    rotation_angle: float = 0.02       # rad / sqrt(rad): roll walk per axial rotation
    time_position: float = 1e-5        # m / sqrt(s): position walk per second, each axis
    time_angle: float = 1e-4           # rad / sqrt(s): orientation walk per second, each axis
    windup_angle: float = 0.2          # rad / sqrt(rad): twist walk per base rotation
    curvature_walk: float = 0.5        # 1/m / sqrt(m): walk of k per insertion

    def variances(self, ds, dtheta, dt):
        """Variances of ``[n_rho (3), n_phi (3)]`` over one step (tip frame)."""
        ds, dtheta = abs(ds), abs(dtheta)
        lateral = self.time_position ** 2 * dt
        axial = lateral + self.insertion_slip ** 2 * ds
        angle = self.insertion_angle ** 2 * ds + self.time_angle ** 2 * dt
        roll = angle + self.rotation_angle ** 2 * dtheta
        return np.array([lateral, lateral, axial, angle, angle, roll])

    def windup_variance(self, dtheta):
        """Variance of the twist's walk over a base rotation ``dtheta`` [rad]."""
        return self.windup_angle ** 2 * abs(dtheta)

    def curvature_variance(self, ds):
        """Variance of the walk of k over an insertion ``ds`` [m]."""
        return self.curvature_walk ** 2 * abs(ds)


@dataclass(frozen=True)
class TrackerNoise:
    """Per-axis standard deviations of a 5-DOF sample (3-D RMS is sqrt(3) x)."""

    position_sigma: float = 2.5e-4              # m, each needle_base axis
    tangent_sigma: float = np.radians(0.3)      # rad, each of the two tilt axes

    def covariance(self):
        """5x5 covariance of the residual [position (3), tangent tilt (2)]."""
        return np.diag([self.position_sigma ** 2] * 3 + [self.tangent_sigma ** 2] * 2)
