"""
Can the needle reach a target from its initial pose? Torus condition (6).

A target with initial tip-frame error ``e`` (eq. 2) is refused when it is not
finite, behind the tip (``e_z <= 0``: the error could only grow), inside the
horn torus of tube radius 1/k around the initial tip axis (condition (6)
fails: the tip circles it, Sec. IV), or farther along the ideal path than the
insertion-depth limit.
"""
from dataclasses import dataclass
from enum import Enum

import numpy as np


class Refusal(str, Enum):
    """Why a target is refused."""

    NOT_FINITE = 'not_finite'
    BEHIND_TIP = 'behind_tip'
    INSIDE_TORUS = 'inside_torus'
    BEYOND_DEPTH = 'beyond_depth_limit'


@dataclass(frozen=True)
class Reachability:
    """``refusal`` is None for an accepted target; ``message`` says why (values in mm)."""

    refusal: Refusal | None
    message: str
    insertion_needed: float     # ideal_insertion_length [m], nan if not defined

    @property
    def ok(self):
        return self.refusal is None


def torus_condition(e, k):
    """Condition (6), on or outside the torus: ``(|e_xy| - 1/k)^2 + e_z^2 >= 1/k^2``."""
    e = np.asarray(e, dtype=float)
    r = 1.0 / np.asarray(k, dtype=float)
    return (np.hypot(e[..., 0], e[..., 1]) - r) ** 2 + e[..., 2] ** 2 >= r * r


def ideal_insertion_length(e, k):
    """
    Return the insertion length [m] of the Sec. IV path (lambda2/lambda1 -> infinity).

    An arc of radius 1/k in the plane of the tip axis and the target until the
    tangent points at the target, then a straight line: the shortest path of
    curvature <= k to the point (Dubins), hence a lower bound on the insertion
    any law needs. Defined for targets satisfying (6).
    """
    e = np.asarray(e, dtype=float)
    r = 1.0 / np.asarray(k, dtype=float)
    lateral, forward = np.hypot(e[..., 0], e[..., 1]), e[..., 2]
    line = np.sqrt(np.maximum((lateral - r) ** 2 + forward ** 2 - r * r, 0.0))
    # arc angle = (direction of target from the arc's centre) - (tangent angle);
    # in [0, pi] for e_z > 0, clipped at 0 against rounding for targets on the axis
    arc = np.arctan2(forward * r - (r - lateral) * line, (r - lateral) * r + forward * line)
    return r * np.maximum(arc, 0.0) + line


def check_target(e, k, depth_limit=np.inf):
    """Accept or refuse one target with initial error ``e`` [m] for curvature ``k`` [1/m]."""
    e = np.asarray(e, dtype=float)
    if not (np.isfinite(k) and k > 0):
        raise ValueError(f'curvature k must be finite and > 0 1/m, got {k}')
    mm = np.array2string(e * 1e3, precision=3, separator=', ')
    if not np.isfinite(e).all():
        return Reachability(Refusal.NOT_FINITE, f'target error {mm} mm is not finite', np.nan)
    if e[2] <= 0:
        return Reachability(Refusal.BEHIND_TIP,
                            f'target {mm} mm is not in front of the tip: '
                            f'e_z = {e[2] * 1e3:.3f} mm <= 0',
                            np.nan)
    if not torus_condition(e, k):
        lateral = np.hypot(e[0], e[1])
        clearance = np.hypot(lateral - 1 / k, e[2]) - 1 / k
        return Reachability(Refusal.INSIDE_TORUS,
                            f'target {mm} mm is inside the torus (6) of radius '
                            f'1/k = {1e3 / k:.1f} mm, '
                            f'{-clearance * 1e3:.3f} mm inside its surface', np.nan)
    needed = float(ideal_insertion_length(e, k))
    if needed > depth_limit:
        return Reachability(Refusal.BEYOND_DEPTH,
                            f'target {mm} mm needs at least {needed * 1e3:.1f} mm of insertion, '
                            f'more than the depth limit {depth_limit * 1e3:.1f} mm', needed)
    return Reachability(None, f'target {mm} mm reachable, ideal insertion {needed * 1e3:.1f} mm',
                        needed)
