"""
Target motion from tissue deformation (Section IX-D, Table III).

The target point moves by ``displacement`` [m] (a vector in needle_base)
along a smooth half-cosine ramp between ``start`` and ``start + duration``
seconds after the insertion starts, as when the phantom is pushed down near
the target coil during the insertion.
"""
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TargetMotion:
    """Displacement profile of the target; zero displacement = a fixed target."""

    displacement: tuple = (0.0, 0.0, 0.0)   # m
    start: float = 2.0                      # s after the goal starts
    duration: float = 10.0                  # s

    def offset(self, t) -> np.ndarray:
        """Target displacement [m] at ``t`` s after the start of the insertion."""
        s = (np.clip((t - self.start) / self.duration, 0.0, 1.0) if self.duration > 0
             else float(t >= self.start))
        return np.asarray(self.displacement, dtype=float) * 0.5 * (1.0 - np.cos(np.pi * s))
