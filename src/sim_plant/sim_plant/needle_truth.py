"""
The true needle of the simulated rig: model (1) driven by the drives' shaft motion.

The tip frame integrates exactly (eq. (7)-(8), needle_model.relative_motion,
one vectorised call per batch) over sub-steps of constant shaft velocity, at
most 1 ms each. The disturbances of a real
insertion are optional and off by default:

- torsional lag: the tip's axial angle follows the base angle through a
  first-order lag of time constant ``torsion_tau`` (a long thin shaft winds up);
- curvature varying with depth: k(d) = k0 (1 + ``curvature_slope`` d);
- buckling: while the carriage is between ``buckle_start`` and
  ``buckle_start + buckle_length`` of insertion, the shaft buckles outside the
  tissue and the tip does not advance.
"""
from dataclasses import dataclass

from needle_model.unicycle import relative_motion
import numpy as np

MAX_STEP = 1e-3  # s


@dataclass(frozen=True)
class NeedleDisturbances:
    """Unmodelled effects, all off by default (SI units)."""

    torsion_tau: float = 0.0        # s; 0 = rigid shaft in torsion
    curvature_slope: float = 0.0    # 1/m: relative curvature change per metre of depth
    buckle_start: float = -1.0      # m of carriage travel; < 0 = no buckling
    buckle_length: float = 0.0      # m of carriage travel lost to buckling


class TrueNeedle:
    """Ground-truth tip pose in needle_base, integrated from the shaft motion."""

    def __init__(self, curvature, disturbances=NeedleDisturbances()):
        self.k0 = float(curvature)
        self.dist = disturbances
        self.reset()

    def reset(self):
        """Back at the entry point: tip frame = needle_base."""
        self.rotation = np.eye(3)
        self.position = np.zeros(3)
        self.carriage = 0.0       # m of carriage travel since reset
        self.depth = 0.0          # m travelled by the tip along its path
        self.base_angle = 0.0     # rad, theta of (20) at the base
        self.tip_angle = 0.0      # rad, axial angle of the tip (lags with torsion)

    def curvature(self):
        """Curvature at the current depth [1/m]."""
        return self.k0 * (1.0 + self.dist.curvature_slope * self.depth)

    def _tip_advance(self, dcarriage):
        """Part of a carriage move that reaches the tip (buckling eats the rest)."""
        d = self.dist
        if d.buckle_start < 0 or d.buckle_length <= 0:
            return dcarriage
        lo, hi = d.buckle_start, d.buckle_start + d.buckle_length
        a, b = self.carriage, self.carriage + dcarriage
        lost = max(0.0, min(b, hi) - max(a, lo)) if b >= a else 0.0
        return dcarriage - lost

    def advance(self, dt, insertion_velocity, rotation_velocity):
        """Move for ``dt`` s with constant shaft velocities [m/s], [rad/s]."""
        n = max(1, int(np.ceil(dt / MAX_STEP - 1e-9)))
        self.advance_substeps(dt / n, [insertion_velocity] * n, [rotation_velocity] * n)

    def advance_substeps(self, h, insertion_velocities, rotation_velocities):
        """
        Sub-steps of ``h`` s (at most MAX_STEP), each with its constant shaft velocities.

        Returns the tip frames ``(R, p)`` at the start of each sub-step and the
        carriage travel [m] at the end of each.
        """
        u1, u2, k, carriage = [], [], [], []
        for v_ins, v_rot in zip(insertion_velocities, rotation_velocities):
            dcar = v_ins * h
            dtip = self._tip_advance(dcar)
            self.carriage += dcar
            self.base_angle += v_rot * h
            if self.dist.torsion_tau > 0:
                dangle = ((self.base_angle - self.tip_angle)
                          * (1 - np.exp(-h / self.dist.torsion_tau)))
            else:
                dangle = self.base_angle - self.tip_angle
            self.tip_angle += dangle
            u1.append(dtip / h)
            u2.append(dangle / h)
            k.append(self.curvature())
            self.depth += dtip
            carriage.append(self.carriage)
        starts = []
        for r_star, p_star in zip(*relative_motion(u1, u2, k, h)):     # eq. (7): g <- g g*
            starts.append((self.rotation, self.position))
            self.rotation, self.position = (self.rotation @ r_star,
                                            self.rotation @ p_star + self.position)
        return starts, carriage
