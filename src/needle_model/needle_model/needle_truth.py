"""
The true needle of the simulated rig and the offline studies: model (1) driven by the shaft.

The tip frame integrates exactly (eq. (7)-(8), needle_model.relative_motion,
one vectorised call per batch) over sub-steps of constant shaft velocity, at
most 1 ms each. The disturbances of a real
insertion are optional and off by default:

- torsional windup (Reed, Okamura and Cowan, IEEE TBME 2009): friction along
  the inserted shaft holds the tip's axial angle while the twist between base
  and tip, base angle minus tip angle, stays within a limit that grows with
  depth, ``windup_at_100mm`` at 100 mm (Coulomb friction on the inserted
  length, the shaft quasi-static: no inertia); past it the tip slips until the
  twist is ``windup_slip_ratio`` of the limit (1: the tip follows at the limit;
  below 1: stick-slip, the tip jumps each time the limit is reached);
- or, without windup, a torsional lag: the tip's axial angle follows the base
  angle through a first-order lag of time constant ``torsion_tau``;
- curvature varying with depth: k(d) = k0 (1 + ``curvature_slope`` d)
  (1 + ``curvature_variation`` s(d)), s a smooth seeded profile along the path
  (``curvature_seed``), the sum of three sines of wavelengths around
  ``curvature_wavelength`` with RMS 1 (tissue layers that bend the needle more
  or less);
- buckling: while the carriage is between ``buckle_start`` and
  ``buckle_start + buckle_length`` of insertion, the shaft buckles outside the
  tissue and the tip does not advance.
"""
from dataclasses import dataclass

import numpy as np

from .unicycle import relative_motion

MAX_STEP = 1e-3  # s
#: Depth at which ``windup_at_100mm`` is the twist limit [m].
WINDUP_DEPTH = 0.1
#: Wavelengths of the curvature profile's sines, relative to ``curvature_wavelength``.
PROFILE_WAVELENGTHS = (0.7, 1.0, 1.6)


@dataclass(frozen=True)
class NeedleDisturbances:
    """Unmodelled effects, all off by default (SI units)."""

    torsion_tau: float = 0.0        # s; 0 = rigid shaft in torsion
    curvature_slope: float = 0.0    # 1/m: relative curvature change per metre of depth
    windup_at_100mm: float = 0.0    # rad: twist the friction holds at 100 mm; 0 = no windup
    windup_slip_ratio: float = 1.0  # twist after a slip, as a fraction of the limit, in (0, 1]
    curvature_variation: float = 0.0    # RMS of the relative curvature variation along the path
    curvature_wavelength: float = 0.03  # m
    curvature_seed: int = 0
    buckle_start: float = -1.0      # m of carriage travel; < 0 = no buckling
    buckle_length: float = 0.0      # m of carriage travel lost to buckling


class TrueNeedle:
    """Ground-truth tip pose in needle_base, integrated from the shaft motion."""

    def __init__(self, curvature, disturbances=NeedleDisturbances()):
        d = disturbances
        if d.windup_at_100mm < 0 or not 0 < d.windup_slip_ratio <= 1:
            raise ValueError(f'windup_at_100mm {d.windup_at_100mm} must be >= 0 and '
                             f'windup_slip_ratio {d.windup_slip_ratio} in (0, 1]')
        if d.curvature_variation < 0 or not d.curvature_wavelength > 0:
            raise ValueError(f'curvature_variation {d.curvature_variation} must be >= 0 and '
                             f'curvature_wavelength {d.curvature_wavelength} > 0')
        self.k0 = float(curvature)
        self.dist = d
        rng = np.random.default_rng(d.curvature_seed)
        self._profile = (2 * np.pi / (d.curvature_wavelength * np.array(PROFILE_WAVELENGTHS)),
                         rng.uniform(0, 2 * np.pi, len(PROFILE_WAVELENGTHS)))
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
        d = self.dist
        k = self.k0 * (1.0 + d.curvature_slope * self.depth)
        if d.curvature_variation:
            k *= 1.0 + d.curvature_variation * self.profile(self.depth)
        return k

    def profile(self, depth):
        """Return the seeded curvature profile s at ``depth`` [m]: mean 0, RMS 1 along the path."""
        wavenumbers, phases = self._profile
        return np.sqrt(2.0 / len(phases)) * np.sum(np.sin(wavenumbers * depth + phases))

    def _tip_turn(self):
        """Return how far the tip turns [rad] in a sub-step in which the base has turned."""
        d, twist = self.dist, self.base_angle - self.tip_angle
        if d.windup_at_100mm > 0:
            limit = d.windup_at_100mm * self.depth / WINDUP_DEPTH
            if abs(twist) <= limit:
                return 0.0                          # friction holds the tip
            return twist - np.copysign(d.windup_slip_ratio * limit, twist)
        return twist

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
            dangle = self._tip_turn()
            if self.dist.torsion_tau > 0 and not self.dist.windup_at_100mm > 0:
                dangle *= 1 - np.exp(-h / self.dist.torsion_tau)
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
