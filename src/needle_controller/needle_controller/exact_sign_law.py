"""
Event-exact simulation of the pure sign law (5) on the error dynamics (3), batched.

Under ``u2 = lambda2 sign(sigma)`` the inputs are constant between events, so
each phase is solved in closed form (10) (``needle_model.error_coefficients``)
and only the event times are searched. The phases of Sec. V-E:

- helical, ``s = sign(sigma) = +-1``: ``u2 = s lambda2`` until ``sign(sigma)``
  changes (the manifold is reached, within 2 pi / q of a tangent state, Sec. V-B);
- circular (sliding on ``sigma = 0``, ``s = 0``): the manifold is attractive
  while ``e_y < 0`` (Sec. V-C) and its equivalent control is ``u2 = 0``, since
  ``de_x/dt = u2 e_y`` must vanish (Filippov solution of the switching law);
  it ends at the tangent state ``e_y = 0``, where sigma jumps to +-pi;

and every run ends when ``e_z`` reaches 0 (Sec. V-F, VI). Events are bracketed
on a grid of ``step`` rotation periods ``2 pi / q`` per window and bisected to
double precision: the result is the exact trajectory of law (5) up to a
missed pair of events within one grid cell, which refining ``step`` rules out.
"""
from needle_model.unicycle import error_coefficients
import numpy as np

from .sliding_surface import sigma


def _error_at(coefficients, t):
    """Eq. (10) at times ``t`` (broadcast against the coefficients' batch)."""
    q, a, b, c, d = coefficients
    qt = (q * t)[..., None]
    return a * np.sin(qt) + b * np.cos(qt) + c * t[..., None] + d


def _event(e, s):
    """Has the phase ended: ``e_z <= 0``; sign(sigma) left s (helical); ``e_y >= 0`` (circular)."""
    return ((e[..., 2] <= 0)
            | ((s != 0) & (s * sigma(e) <= 0))
            | ((s == 0) & (e[..., 1] >= 0)))


def simulate_sign_law(e0, k, lambda1, lambda2, step=1 / 16, bisections=52, max_windows=100_000):
    """
    Run law (5) from errors ``e0`` ``(n, 3)`` [m] until ``e_z = 0``.

    ``k``, ``lambda1``, ``lambda2`` broadcast to ``(n,)``. Returns the errors at
    the ``e_z = 0`` crossing ``(n, 3)``, its times ``(n,)`` [s] and the number of
    phases per run.
    """
    e = np.array(e0, dtype=float)
    n = len(e)
    k, lambda1, lambda2 = (np.broadcast_to(np.asarray(x, dtype=float), (n,))
                           for x in (k, lambda1, lambda2))
    s = np.sign(sigma(e))
    t_end = np.zeros(n)
    phases = np.ones(n, dtype=int)
    active = e[:, 2] > 0
    fractions = np.arange(1, int(np.ceil(1 / step)) + 1) / np.ceil(1 / step)
    for _ in range(max_windows):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            return e, t_end, phases
        si = s[idx]
        coefficients = error_coefficients(e[idx], lambda1[idx], si * lambda2[idx], k[idx])
        window = 2 * np.pi / coefficients[0]
        grid = window[:, None] * fractions
        hits = _event(_error_at(tuple(x[:, None] for x in coefficients), grid), si[:, None])
        found = hits.any(axis=1)
        first = hits.argmax(axis=1)
        hi = np.where(found, grid[np.arange(idx.size), first], window)
        lo = np.where(found & (first > 0), grid[np.arange(idx.size), first - 1], 0.0)
        for _ in range(bisections):
            mid = 0.5 * (lo + hi)
            hit = _event(_error_at(coefficients, mid), si) & found
            hi = np.where(hit, mid, hi)
            lo = np.where(hit | ~found, lo, mid)
        e_new = _error_at(coefficients, hi)
        stopped = e_new[:, 2] <= 0
        sig = sigma(e_new)
        s_new = np.where(si != 0, np.where(np.abs(sig) < np.pi / 2, 0.0, -si),   # manifold reached
                         np.where(sig >= 0, 1.0, -1.0))                          # tangent state
        e[idx], t_end[idx] = e_new, t_end[idx] + hi
        s[idx] = np.where(found & ~stopped, s_new, si)
        phases[idx] += found & ~stopped
        active[idx] = ~stopped
    raise RuntimeError(f'{active.sum()} runs did not reach e_z = 0 within {max_windows} windows')
