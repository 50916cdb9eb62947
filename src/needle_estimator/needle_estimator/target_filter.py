"""
Kalman filter of the target coil's position (moving target, Sec. IX-D).

The controller steers at the target the coil reports; a raw sample carries the
tracker's position noise (0.25 mm per axis by default), so aiming at the last
raw sample leaves that noise in the final tip error.  The target moves slowly
with the tissue (about 10 mm over the insertion), so a constant-velocity model
with white acceleration noise -- ``filterpy.kalman.KalmanFilter`` with
``filterpy.common.Q_continuous_white_noise`` -- averages the noise while it
follows the motion.  Samples are gated on their Mahalanobis distance
(chi-square, 3 DOF); after ``max_consecutive_rejections`` rejections in a row,
or a gap longer than ``timeout``, the next sample restarts the filter (the
coil moved, or it is a new one).  State order: ``[x, y, z, vx, vy, vz]``.
"""
import math

from filterpy.common import Q_continuous_white_noise
from filterpy.kalman import KalmanFilter
import numpy as np
from scipy.stats import chi2

from .tip_filter import SampleOutcome

_H = np.hstack([np.eye(3), np.zeros((3, 3))])


class TargetFilter:
    """
    Target position [m] from noisy coil samples [s, m].

    ``position_noise`` [m]: per-axis standard deviation of a sample.
    ``acceleration_noise`` [m/s^1.5]: spectral density (square root) of the
    white acceleration that moves the target.  ``initial_speed`` [m/s]:
    standard deviation of the velocity at the first sample.
    """

    def __init__(self, position_noise=2.5e-4, acceleration_noise=1e-4, initial_speed=2e-3,
                 gate_probability=0.999, max_consecutive_rejections=20, timeout=1.0):
        self.acceleration_noise = acceleration_noise
        self.initial_speed = initial_speed
        self.gate = chi2.ppf(gate_probability, 3)
        self.max_consecutive_rejections = max_consecutive_rejections
        self.timeout = timeout
        self._kf = KalmanFilter(dim_x=6, dim_z=3)
        self._kf.H = _H
        self._kf.R = np.eye(3) * position_noise ** 2
        self.restarts = 0
        self.reset()

    def reset(self):
        """Forget the target; the next usable sample initialises."""
        self.time = math.nan
        self.consecutive_rejections = 0

    @property
    def initialised(self):
        return not math.isnan(self.time)

    @property
    def position(self):
        return self._kf.x[:3, 0].copy()

    def update(self, stamp, position) -> SampleOutcome:
        """Fuse one coil sample taken at ``stamp`` [s]."""
        z = np.asarray(position, dtype=float).reshape(3, 1)
        if not all(math.isfinite(v) for v in z.flat) or not math.isfinite(stamp):
            return SampleOutcome.SKIPPED
        if self.initialised and stamp <= self.time:
            return SampleOutcome.DROPPED
        if self.initialised and stamp - self.time > self.timeout:
            self._restart()
        if not self.initialised:
            self._kf.x = np.vstack([z, np.zeros((3, 1))])
            self._kf.P = np.diag(np.r_[np.diag(self._kf.R), [self.initial_speed ** 2] * 3])
            self.time = stamp
            return SampleOutcome.INITIALISED
        dt = stamp - self.time
        f = np.eye(6)
        f[:3, 3:] = np.eye(3) * dt
        q = np.kron(Q_continuous_white_noise(2, dt, self.acceleration_noise ** 2), np.eye(3))
        self._kf.predict(F=f, Q=q)
        self.time = stamp
        y = z - _H @ self._kf.x
        s = _H @ self._kf.P @ _H.T + self._kf.R
        if (y.T @ np.linalg.solve(s, y)).item() > self.gate:
            self.consecutive_rejections += 1
            if self.consecutive_rejections >= self.max_consecutive_rejections:
                self._restart()
            return SampleOutcome.REJECTED
        self._kf.update(z)
        self.consecutive_rejections = 0
        return SampleOutcome.FUSED

    def _restart(self):
        self.reset()
        self.restarts += 1
