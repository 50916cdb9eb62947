"""
Torsional windup of the shaft as a play (backlash) operator.

Friction along the inserted shaft holds the tip's axial angle while the twist
``w``, base angle minus tip angle, stays within a limit that grows with the
inserted length, ``windup_at_100mm`` at 100 mm (Coulomb friction on the
inserted length, the shaft quasi-static: Reed, Okamura and Cowan, IEEE TBME
2009).  A turn of the base first winds the shaft up; only the turn past the
limit reaches the tip, whose rate u2 in model (1) is the base rate less the
rate of the twist.
"""
WINDUP_DEPTH = 0.1   # m: the inserted length at which ``windup_at_100mm`` is the limit


def windup_limit(windup_at_100mm, depth):
    """Twist [rad] the friction holds at ``depth`` [m] of insertion."""
    return windup_at_100mm * max(depth, 0.0) / WINDUP_DEPTH


def wind(w, dtheta, limit):
    """
    Twist after the base turns by ``dtheta`` [rad], and its derivative in ``w``.

    The derivative is 1 while the friction holds the tip, 0 once the tip
    follows at the limit.
    """
    wound = w + dtheta
    if abs(wound) <= limit:
        return wound, 1.0
    return limit if wound > 0 else -limit, 0.0
