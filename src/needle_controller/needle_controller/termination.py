"""
When to stop inserting (Sec. IV, V-F).

``d||e||^2/dt = -2 e_z u1``: the error decreases while the target is in front
of the tip, so insertion stops once ``e_z <= 0`` (the error stopped
decreasing), when ``||e||`` is within a tolerance, or at the insertion-depth
limit. A non-finite error (lost tracking) also stops.
"""
from dataclasses import dataclass
from enum import IntEnum

import numpy as np


class Stop(IntEnum):
    """Why an insertion ended; RUNNING while it has not."""

    RUNNING = 0
    REACHED = 1         # ||e|| < tolerance
    PASSED = 2          # e_z <= 0: the error stopped decreasing
    DEPTH_LIMIT = 3     # inserted depth >= depth limit
    INVALID_ERROR = 4   # e not finite


@dataclass(frozen=True)
class StopCriteria:
    """Termination test; ``stop_when_passed=False`` for trajectory tracking (22)."""

    tolerance: float = 0.0              # [m]; stop once ||e|| < tolerance (0: never)
    depth_limit: float = np.inf         # [m] of insertion
    stop_when_passed: bool = True

    def __post_init__(self):
        if not self.tolerance >= 0:
            raise ValueError(f'tolerance must be >= 0 m, got {self.tolerance}')
        if not self.depth_limit > 0:
            raise ValueError(f'depth_limit must be > 0 m, got {self.depth_limit}')

    def check(self, e, depth):
        """
        :class:`Stop` codes (int array) for errors ``e`` ``(..., 3)`` [m].

        After ``depth`` [m] of insertion; priority INVALID_ERROR, REACHED, PASSED, DEPTH_LIMIT.
        """
        e = np.asarray(e, dtype=float)
        code = np.where(np.asarray(depth) >= self.depth_limit, int(Stop.DEPTH_LIMIT),
                        int(Stop.RUNNING))
        code = np.where(self.stop_when_passed & (e[..., 2] <= 0), int(Stop.PASSED), code)
        code = np.where(np.linalg.norm(e, axis=-1) < self.tolerance, int(Stop.REACHED), code)
        return np.where(np.isfinite(e).all(axis=-1), code, int(Stop.INVALID_ERROR))
