"""
The Section VIII-C trajectory-tracking simulation (Fig. 3).

Law (22) with the paper's parameters tracks the shrinking spiral (23) from
``t = 0`` to 25 s, the tip frame starting aligned with the global axes at
``p_d(0)`` (so the path's tangent is 4.6 deg off the needle axis). The desired
path's curvature kappa(t) grows as the spiral's radius shrinks; the error grows
once kappa approaches the needle's curvature k (Sec. VIII-D: at about 75 %).
"""
from dataclasses import dataclass

import numpy as np

from .closed_loop import simulate
from .error_bound import error_bound
from .laws import TrackingLaw
from .termination import StopCriteria


@dataclass(frozen=True)
class Spiral:
    """Desired path (23): ``[(A - alpha t) cos(wt) - A, B t^2, (A - alpha t) sin(wt)]``."""

    a: float = 0.300        # A [m]
    b: float = 0.4e-3       # B [m/s^2]
    alpha: float = 0.012    # [m/s]
    omega: float = 0.5      # [rad/s]

    def derivatives(self, t):
        """Position, velocity and acceleration at times ``t`` [s], each ``(..., 3)``."""
        t = np.asarray(t, dtype=float)
        al, w = self.alpha, self.omega
        rho, c, s = self.a - al * t, np.cos(w * t), np.sin(w * t)
        p = np.stack([rho * c - self.a, self.b * t * t, rho * s], axis=-1)
        v = np.stack([-al * c - rho * w * s, 2 * self.b * t, -al * s + rho * w * c], axis=-1)
        acc = np.stack([2 * al * w * s - rho * w * w * c, np.full_like(t, 2 * self.b),
                        -2 * al * w * c - rho * w * w * s], axis=-1)
        return p, v, acc

    def reference(self, t):
        """``(p_d, p_d_dot)`` for :func:`closed_loop.simulate`."""
        p, v, _ = self.derivatives(t)
        return p, v

    def curvature(self, t):
        """Return the curvature kappa = ``|p' x p''| / |p'|^3`` [1/m]."""
        _, v, acc = self.derivatives(t)
        return np.linalg.norm(np.cross(v, acc), axis=-1) / np.linalg.norm(v, axis=-1) ** 3


@dataclass(frozen=True)
class TrackingResult:
    t: np.ndarray               # [s]
    p: np.ndarray               # tip path [m]
    p_d: np.ndarray             # desired path [m]
    error: np.ndarray           # ||e|| [m]
    kappa_ratio: np.ndarray     # kappa(t) / k of the desired path
    bound: float                # stationary bound beta_1 / k of (14) [m]
    u1_peak: float              # [m/s]

    def onset(self, threshold):
        """
        ``(t, kappa/k)`` at the last time ``||e|| <= threshold`` [m].

        From then on the error exceeds it for good. With ``threshold = bound`` (the reference line
        of the paper's error plot) this is where the error starts to grow.
        """
        i = np.flatnonzero(self.error <= threshold)[-1]
        return self.t[i], self.kappa_ratio[i]


def run_fig3(rate=10_000.0, k=10.0, spiral=Spiral(), duration=25.0, u1_max=0.5):
    """
    Simulate Fig. 3 (lambda1 = 5 mm/s, lambda2 = 2 pi rad/s, k_p = 0.5 /s, epsilon = 1 deg).

    ``u1_max`` is above the path's speed (max 150 mm/s), so it never binds.
    The default rate resolves the 1 deg boundary layer: the sampled layer's
    loop gain ``(lambda2/lambda1) u1 dt / epsilon`` is about 1 at 150 mm/s
    (at 1 kHz it is 11 and the loop chatters across the layer).
    """
    lambda1, lambda2 = 0.005, 2 * np.pi
    law = TrackingLaw(lambda1, lambda2, k_p=0.5, u1_max=u1_max, epsilon=np.radians(1.0))
    p0 = spiral.reference(0.0)[0]
    res = simulate(law, k, np.eye(3), p0, spiral.reference, duration, rate=rate,
                   criteria=StopCriteria(stop_when_passed=False), record=True)
    h = res.history
    return TrackingResult(h.t, h.p, h.p_d, np.linalg.norm(h.e, axis=-1), spiral.curvature(h.t) / k,
                          float(error_bound(lambda1, lambda2, k)), float(h.u1.max()))
