"""
The sliding surface sigma of eq. (4) and the switching term of laws (5), (19).

Conventions (Fig. 1): model (1) curves the tip towards its -y axis, so the
needle heads for the target when the target lies in the tip's -y half of the
yz plane: ``e_x = 0, e_y < 0``, i.e. ``sigma = 0``. ``sigma > 0`` when
``e_x > 0``. Rotating the tip by an angle phi about its z axis changes sigma by
exactly -phi, so ``u2 = lambda2 sign(sigma)`` turns the tip towards the
manifold along the shorter way.
"""
import numpy as np


def sigma(e):
    """``sigma = atan2(e_x, -e_y)`` in [-pi, pi], eq. (4), for errors ``(..., 3)``."""
    e = np.asarray(e, dtype=float)
    return np.arctan2(e[..., 0], -e[..., 1])


def switching(s, epsilon):
    """``sign(s)`` for ``epsilon == 0`` (law 5), else ``s/epsilon`` saturated at +-1 (law 19)."""
    s = np.asarray(s, dtype=float)
    if epsilon == 0:
        return np.sign(s)
    return np.clip(s / epsilon, -1.0, 1.0)
