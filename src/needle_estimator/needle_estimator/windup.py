"""
Torsional windup of the shaft as a play (backlash) operator.

Friction along the inserted shaft holds the tip's axial angle while the twist
``w``, base angle minus tip angle, stays within a limit that grows with the
inserted length, ``windup_at_100mm`` at 100 mm (Coulomb friction on the
inserted length, the shaft quasi-static: Reed, Okamura and Cowan, IEEE TBME
2009).  A turn of the base first winds the shaft up; only the turn past the
limit reaches the tip, whose rate u2 in model (1) is the base rate less the
rate of the twist.

With stick-slip the tip jumps each time the twist reaches the limit, back to
``slip_ratio`` of it, so while the tip follows, the twist runs in a sawtooth
between the two.  The filter takes its mean, ``(1 + slip_ratio) / 2`` of the
limit, as the play operator's limit, and the sawtooth's spread (variance
``((1 - slip_ratio) limit)^2 / 12``) as an error that is forgotten over the
base turn of one slip, ``(1 - slip_ratio) limit`` (first order, Gauss-Markov).
"""
import math

WINDUP_DEPTH = 0.1   # m: the inserted length at which ``windup_at_100mm`` is the limit


def windup_limit(windup_at_100mm, depth):
    """Twist [rad] the friction holds at ``depth`` [m] of insertion."""
    return windup_at_100mm * max(depth, 0.0) / WINDUP_DEPTH


def wind(w, dtheta, limit, slip_ratio=1.0):
    """
    Twist after the base turns by ``dtheta`` [rad], and how its error moves.

    Returns the twist, the part of its error kept, its change per error of
    the limit, and the variance added.  The part kept is 1 while the friction
    holds the tip; once the tip follows, 0 without stick-slip (the twist is
    the limit), and the Gauss-Markov factor of the turn past the mean limit
    with it.
    """
    mean = 0.5 * (1.0 + slip_ratio)
    wound = w + dtheta
    if abs(wound) <= mean * limit:
        return wound, 1.0, 0.0, 0.0
    spread = (1.0 - slip_ratio) * limit
    kept = math.exp(-(abs(wound) - mean * limit) / spread) if spread > 0 else 0.0
    return (math.copysign(mean * limit, wound), kept, math.copysign((1.0 - kept) * mean, wound),
            spread ** 2 / 12.0 * (1.0 - kept ** 2))
