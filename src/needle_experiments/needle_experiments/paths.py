"""Desired tip trajectories p_d(t) for the tracking law (22).

eq24: the paper's experimental trajectory (Sec. IX-C),
p_d = [A t sin(w t), A t (cos(w t) - 1), B t] in the initial tip frame.
Sampled with exact velocities for the Steer action's TrajectoryPoint list.
"""
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Trajectory:
    """Eq. (24) with A [m/s^2], B [m/s], w [rad/s], sampled every ``step`` s for ``duration`` s."""

    A: float
    B: float
    w: float
    duration: float
    step: float = 0.05

    def times(self) -> np.ndarray:
        n = int(round(self.duration / self.step))
        return np.linspace(0.0, n * self.step, n + 1)

    def position(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        wt = self.w * t
        return np.stack([self.A * t * np.sin(wt), self.A * t * (np.cos(wt) - 1.0), self.B * t], -1)

    def velocity(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        wt = self.w * t
        return np.stack([self.A * (np.sin(wt) + wt * np.cos(wt)),
                         self.A * (np.cos(wt) - 1.0 - wt * np.sin(wt)),
                         np.full_like(t, self.B)], -1)

    def curvature(self, t) -> np.ndarray:
        """Curvature of the path [1/m] at ``t`` (|v x a| / |v|^3)."""
        t = np.asarray(t, dtype=float)
        h = 1e-4
        v = self.velocity(t)
        a = (self.velocity(t + h) - self.velocity(t - h)) / (2 * h)
        return np.linalg.norm(np.cross(v, a), axis=-1) / np.linalg.norm(v, axis=-1) ** 3


def trajectory_from(raw: dict) -> Trajectory:
    """A Trajectory from its config mapping ``{form: eq24, A, B, w, duration, step}``."""
    raw = dict(raw)
    form = raw.pop('form', None)
    if form != 'eq24':
        raise ValueError(f"form = {form!r}: only 'eq24' is defined")
    traj = Trajectory(**{k: float(v) for k, v in raw.items()})
    if traj.duration <= 0 or traj.step <= 0 or traj.B <= 0:
        raise ValueError('duration, step and B must be > 0')
    return traj
