"""
Can the needle reach a target from its initial pose? Torus condition (6).

A target with initial tip-frame error ``e`` (eq. 2) is refused when it is not
finite, behind the tip (``e_z <= 0``: the error could only grow), inside the
horn torus of tube radius 1/k around the initial tip axis (condition (6)
fails: the tip circles it, Sec. IV), carried inside it (or passed) by the
alignment turn the law starts with, or farther along the ideal path than the
insertion-depth limit.

Condition (6) is ``F(e) = (|e_xy| - 1/k)^2 + e_z^2 - 1/k^2 >= 0``. Along model
(3), with ``e_xy = |e_xy| (sin sigma, -cos sigma)``, ``dF/dt = -2 u1 e_z (1 - cos
sigma)``: F stays constant on the manifold ``sigma = 0`` and falls while the
bevel points off the target. For finite lambda2 the initial turn to the
manifold inserts with the bevel off, so (6) at t = 0 does not suffice (Sec.
V-D assumes the turn done before insertion); (6) is checked at the turn's end,
the smallest F along it.
"""
from dataclasses import dataclass
from enum import Enum

from needle_model.unicycle import error_coefficients, propagate_error
import numpy as np

from .sliding_surface import sigma


class Refusal(str, Enum):
    """Why a target is refused."""

    NOT_FINITE = 'not_finite'
    BEHIND_TIP = 'behind_tip'
    INSIDE_TORUS = 'inside_torus'
    LOST_IN_TURN = 'lost_in_alignment_turn'
    BEYOND_DEPTH = 'beyond_depth_limit'


@dataclass(frozen=True)
class Reachability:
    """``refusal`` is None for an accepted target; ``message`` says why (values in mm)."""

    refusal: Refusal | None
    message: str
    insertion_needed: float     # [m] turn + ideal_insertion_length after it, nan if undefined

    @property
    def ok(self):
        return self.refusal is None


def torus_excess(e, k):
    """``F(e) = (|e_xy| - 1/k)^2 + e_z^2 - 1/k^2`` [m^2]; condition (6) is ``F >= 0``."""
    e = np.asarray(e, dtype=float)
    r = 1.0 / np.asarray(k, dtype=float)
    return (np.hypot(e[..., 0], e[..., 1]) - r) ** 2 + e[..., 2] ** 2 - r * r


def torus_condition(e, k):
    """Condition (6), on or outside the torus: ``(|e_xy| - 1/k)^2 + e_z^2 >= 1/k^2``."""
    return torus_excess(e, k) >= 0


def clearance(excess, k):
    """Distance [m] outside the torus surface (negative inside) of a point with ``F = excess``."""
    r = 1.0 / np.asarray(k, dtype=float)
    return np.sqrt(np.maximum(r * r + excess, 0.0)) - r


@dataclass(frozen=True)
class AlignmentTurn:
    """The turn law (5), (19) starts with: ``u2 = lambda2 sign(sigma)`` to |sigma| <= epsilon."""

    angle: float        # rotation [rad]
    duration: float     # [s]
    insertion: float    # [m], lambda1 * duration
    e: np.ndarray       # error (2) at its end [m]
    layer_loss: float   # estimated fall of F (6) [m^2] while sigma settles in the boundary layer


GRID = 32               # search points per rotation period 2 pi / q (and per refinement)
REFINEMENTS = 3         # bracket width 2 pi / q / GRID^(1 + REFINEMENTS)


def alignment_turn(e, k, law):
    """
    Predict the initial turn of ``law`` (a :class:`SlidingModeLaw`) from error ``e`` [m], eq. (7).

    The inputs ``u1 = lambda1``, ``u2 = lambda2 sign(sigma(e))`` stay constant
    until ``|sigma| <= epsilon`` (sigma = 0 for law (5)) or ``e_z <= 0`` (the
    run stops), so (7) gives the error along the turn. Under the law sigma
    never passes +-pi (``e_x`` only reaches 0 with ``e_y < 0``, Sec. V-B), and
    the manifold is reached within ``tau + 2 pi / q`` (Sec. V-B, tau from the
    coefficients (10)): the horizon searched. In the boundary layer sigma then
    decays about as ``exp(-lambda2 t / epsilon)`` from ``sigma_1 = min(|sigma|,
    epsilon)``; integrating ``dF/dt >= -u1 e_z sigma^2`` gives ``layer_loss =
    lambda1 e_z sigma_1^2 epsilon / (2 lambda2)``.
    """
    e = np.asarray(e, dtype=float)
    lambda1, lambda2, epsilon = law.lambda1, law.lambda2, law.epsilon
    duration = 0.0
    s0 = float(sigma(e))
    if abs(s0) > epsilon and e[2] > 0:
        u2 = np.copysign(lambda2, s0)
        q, a, b, c, d = error_coefficients(e, lambda1, u2, k)
        horizon = max(abs(d[0]) - np.hypot(a[0], b[0]), 0.0) / abs(c[0]) + 2 * np.pi / q

        def ended(t):
            err = propagate_error(e, lambda1, u2, k, t)
            return (np.sign(u2) * sigma(err) <= epsilon) | (err[..., 2] <= 0)

        lo, hi = 0.0, float(horizon)
        points = int(np.ceil(GRID * horizon * q / (2 * np.pi))) + 1
        for _ in range(1 + REFINEMENTS):
            t = np.linspace(lo, hi, points)
            done = ended(t)
            if not done.any():
                raise RuntimeError(f'no end of the alignment turn within {horizon:.3f} s')
            first = int(np.argmax(done))
            lo, hi, points = t[max(first - 1, 0)], t[first], GRID + 1
        duration = float(hi)
        e = propagate_error(e, lambda1, u2, k, duration)
    settle = min(abs(float(sigma(e))), epsilon)
    return AlignmentTurn(lambda2 * duration, duration, lambda1 * duration, e,
                         lambda1 * max(e[2], 0.0) * settle ** 2 * epsilon / (2 * lambda2))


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


def check_target(e, k, depth_limit=np.inf, law=None):
    """
    Accept or refuse one target with initial error ``e`` [m] for curvature ``k`` [1/m].

    With ``law`` (the :class:`SlidingModeLaw` of the goal) its predicted
    :func:`alignment_turn` must keep (6), less the turn's ``layer_loss``, and
    ``e_z > 0``; the insertion needed then counts the turn's.
    """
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
    torus = f'the torus (6) of radius 1/k = {1e3 / k:.1f} mm'
    start = float(clearance(torus_excess(e, k), k))
    if not torus_condition(e, k):
        return Reachability(Refusal.INSIDE_TORUS,
                            f'target {mm} mm is inside {torus}, '
                            f'{-start * 1e3:.3f} mm inside its surface', np.nan)
    turn = alignment_turn(e, k, law) if law is not None else None
    if turn is not None:
        what = (f'the alignment turn of {np.degrees(turn.angle):.0f} deg ({turn.duration:.2f} s, '
                f'{turn.insertion * 1e3:.1f} mm of insertion)')
        if turn.e[2] <= 0:
            return Reachability(Refusal.LOST_IN_TURN,
                                f'{what} passes target {mm} mm: e_z reaches 0 before the bevel '
                                'points at it', np.nan)
        left = float(clearance(torus_excess(turn.e, k) - turn.layer_loss, k))
        if left < 0:
            return Reachability(Refusal.LOST_IN_TURN,
                                f'{what} carries target {mm} mm inside {torus}, '
                                f'{-left * 1e3:.3f} mm inside its surface (it starts '
                                f'{start * 1e3:.3f} mm outside)', np.nan)
    needed = (float(ideal_insertion_length(e, k)) if turn is None
              else turn.insertion + float(ideal_insertion_length(turn.e, k)))
    if needed > depth_limit:
        return Reachability(Refusal.BEYOND_DEPTH,
                            f'target {mm} mm needs at least {needed * 1e3:.1f} mm of insertion, '
                            f'more than the depth limit {depth_limit * 1e3:.1f} mm', needed)
    return Reachability(None, f'target {mm} mm reachable, ideal insertion {needed * 1e3:.1f} mm'
                        + (f' ({what} included)' if turn else ''), needed)
