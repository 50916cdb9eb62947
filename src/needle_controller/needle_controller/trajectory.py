"""
A desired tip trajectory p_d(t) for the tracking law (22), sampled and interpolated.

A Steer goal in trajectory mode carries samples ``(t_i, p_i, v_i)``: time from
the goal's start [s], desired position [m] and desired velocity dp_d/dt [m/s]
in needle_base. Between samples both are interpolated linearly in time; before
the first sample they hold the first one, after the last one the last one (the
goal ends at the last time, :attr:`Trajectory.end`).
"""
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Trajectory:
    """Samples of ``p_d(t)`` and ``dp_d/dt(t)``; build with :meth:`from_samples`."""

    t: np.ndarray   # (n,) [s], strictly increasing, t[0] >= 0
    p: np.ndarray   # (n, 3) [m]
    v: np.ndarray   # (n, 3) [m/s]

    @classmethod
    def from_samples(cls, t, p, v):
        """
        Return the validated trajectory; ValueError naming the problem.

        It needs at least 2 samples, finite values, times >= 0 and strictly increasing.
        """
        t = np.asarray(t, dtype=float).reshape(-1)
        p = np.asarray(p, dtype=float).reshape(-1, 3)
        v = np.asarray(v, dtype=float).reshape(-1, 3)
        if len(t) < 2:
            raise ValueError(f'trajectory needs at least 2 points, got {len(t)}')
        if not (len(p) == len(v) == len(t)):
            raise ValueError(f'trajectory has {len(t)} times, {len(p)} positions, {len(v)} '
                             'velocities')
        for name, a in (('time_from_start', t), ('position', p), ('velocity', v)):
            bad = np.flatnonzero(~np.isfinite(a).reshape(len(t), -1).all(axis=1))
            if len(bad):
                raise ValueError(f'trajectory point {bad[0]} has a non-finite {name}')
        if t[0] < 0:
            raise ValueError(f'trajectory starts at t = {t[0]:.3f} s < 0')
        steps = np.diff(t)
        if np.any(steps <= 0):
            i = int(np.flatnonzero(steps <= 0)[0])
            raise ValueError(f'trajectory times not strictly increasing: point {i + 1} at '
                             f'{t[i + 1]:.3f} s after point {i} at {t[i]:.3f} s')
        return cls(t, p, v)

    @property
    def end(self) -> float:
        """Time of the last sample [s]: the goal ends there."""
        return float(self.t[-1])

    def at(self, t):
        """``(p_d, dp_d/dt)`` at time ``t`` [s] from the goal's start, linearly interpolated."""
        t = float(t)
        p = np.array([np.interp(t, self.t, self.p[:, i]) for i in range(3)])
        v = np.array([np.interp(t, self.t, self.v[:, i]) for i in range(3)])
        return p, v
