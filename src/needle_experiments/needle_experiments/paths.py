"""
Desired tip trajectories p_d(t) for the tracking law (22).

eq24: the paper's experimental trajectory (Sec. IX-C),
p_d = [A t sin(w t), A t (cos(w t) - 1), B t] in the initial tip frame.
Sampled with exact velocities for the Steer action's TrajectoryPoint list.
A CSV file gives p_d(t) by its samples instead (:func:`trajectory_from_csv`).
"""
from dataclasses import dataclass
from pathlib import Path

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
    """Return a Trajectory from its config mapping ``{form: eq24, A, B, w, duration, step}``."""
    raw = dict(raw)
    form = raw.pop('form', None)
    if form != 'eq24':
        raise ValueError(f"form = {form!r}: only 'eq24' is defined")
    traj = Trajectory(**{k: float(v) for k, v in raw.items()})
    if traj.duration <= 0 or traj.step <= 0 or traj.B <= 0:
        raise ValueError('duration, step and B must be > 0')
    return traj


#: Columns of a trajectory CSV file: t [s], p_d [m], then optionally v_d [m/s], in needle_base.
CSV_COLUMNS = ('t', 'x', 'y', 'z', 'vx', 'vy', 'vz')


@dataclass(frozen=True, eq=False)
class SampledTrajectory:
    """
    p_d(t) by samples: times ``t`` [s] from 0, positions ``p`` [m], velocities ``v`` [m/s].

    Offers what a Steer goal is built from (``times``, ``position``, ``velocity``,
    ``duration``), as :class:`Trajectory` does; between samples linear in time.
    """

    t: np.ndarray
    p: np.ndarray
    v: np.ndarray

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def times(self) -> np.ndarray:
        return self.t

    def position(self, t) -> np.ndarray:
        return np.stack([np.interp(t, self.t, self.p[:, i]) for i in range(3)], -1)

    def velocity(self, t) -> np.ndarray:
        return np.stack([np.interp(t, self.t, self.v[:, i]) for i in range(3)], -1)


def trajectory_from_csv(path) -> SampledTrajectory:
    """
    Read a CSV trajectory: a header naming the columns t,x,y,z and optionally vx,vy,vz.

    Times must start at 0 and increase strictly; without velocity columns v_d is
    the finite-difference derivative of p_d. Raises ValueError naming the problem.
    """
    text = Path(path).read_text()
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.startswith('#')]
    header = tuple(c.strip() for c in lines[0].split(',')) if lines else ()
    if header not in (CSV_COLUMNS[:4], CSV_COLUMNS):
        raise ValueError(f"{path}: header {','.join(header)!r}: must be "
                         f"{','.join(CSV_COLUMNS[:4])!r} or {','.join(CSV_COLUMNS)!r}")
    try:
        rows = np.array([[float(v) for v in ln.split(',')] for ln in lines[1:]], dtype=float)
    except ValueError as exc:
        raise ValueError(f'{path}: {exc}') from None
    if rows.ndim != 2 or rows.shape[0] < 2 or rows.shape[1] != len(header):
        raise ValueError(f'{path}: need at least 2 rows of {len(header)} numbers')
    if not np.isfinite(rows).all():
        raise ValueError(f'{path}: values must be finite')
    t, p = rows[:, 0], rows[:, 1:4]
    if t[0] != 0.0 or not (np.diff(t) > 0).all():
        raise ValueError(f'{path}: times must start at 0 and increase strictly')
    v = rows[:, 4:7] if len(header) == len(CSV_COLUMNS) else np.gradient(p, t, axis=0)
    return SampledTrajectory(t, p, v)
