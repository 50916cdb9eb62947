"""
The Section VIII-C trajectory-tracking simulation (Fig. 3).

Law (22) with the paper's parameters tracks the shrinking spiral (23) from
``t = 0`` to 25 s, the tip frame starting aligned with the global axes at
``p_d(0)`` (so the path's tangent is 4.6 deg off the needle axis). The desired
path's curvature kappa(t) grows as the spiral's radius shrinks; the error grows
once kappa approaches the needle's curvature k (Sec. VIII-D: at about 75 %).

The loop is the continuous-time one the paper simulates (the boundary layer
makes it an initial-value problem for standard integrators, Sec. VIII-A),
integrated by Heun's method on SE(3): the body twist of (1) is linear in
(u1, u2), so a step of length h moves the tip exactly (``propagate``) under
the mean of the inputs at its start and at the end of a trial step under the
start's inputs. The node's sampled-data loop (inputs held between updates,
:func:`closed_loop.simulate`) converges to it only at first order in the
update interval, too slowly to pin the growing error down past 0.85 k.
"""
from dataclasses import dataclass

from needle_model.unicycle import propagate, tip_error
import numpy as np

from .error_bound import error_bound
from .laws import RotationState, TrackingLaw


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

    def error_at(self, t):
        """``||e||`` [m] at the update nearest to time ``t`` [s]."""
        return self.error[np.argmin(np.abs(self.t - t))]

    def figures(self):
        """Return the study's figures by name (SI): error onsets, errors, peak insertion speed."""
        t_grow, ratio_grow = self.onset(self.bound)
        t_mm, ratio_mm = self.onset(1e-3)
        return {'growth onset t [s]': t_grow, 'growth onset kappa/k': ratio_grow,
                'above 1 mm from t [s]': t_mm, 'above 1 mm from kappa/k': ratio_mm,
                'error at 16 s [m]': self.error_at(16.0), 'final error [m]': self.error[-1],
                'peak u1 [m/s]': self.u1_peak}


def run_fig3(rate=20_000.0, k=10.0, spiral=Spiral(), duration=25.0, u1_max=0.5):
    """
    Simulate Fig. 3 (lambda1 = 5 mm/s, lambda2 = 2 pi rad/s, k_p = 0.5 /s, epsilon = 1 deg).

    ``rate`` integration steps per second. The explicit step is stable while
    the layer's gain ``(lambda2/lambda1) u1 / epsilon`` times h stays below 2,
    i.e. above 5.4 kHz at the path's 150 mm/s. The default is chosen so that
    halving the step changes the study's figures by less than 1 % (``design_study
    --fig3 --convergence``). ``u1_max`` is above the path's speed, so it never binds.
    """
    lambda1, lambda2 = 0.005, 2 * np.pi
    law = TrackingLaw(lambda1, lambda2, k_p=0.5, u1_max=u1_max, epsilon=np.radians(1.0))
    state, h = RotationState(), 1.0 / rate
    t = np.arange(int(round(duration * rate)) + 1) * h
    p_d, v_d = spiral.reference(t)
    speed = np.linalg.norm(v_d, axis=-1)
    r, p = np.eye(3), p_d[0]
    tip, error, u1_peak = np.empty_like(p_d), np.empty(len(t)), 0.0

    def inputs(i, r, p):
        e = tip_error(r, p, p_d[i])
        u1, u2, _ = law.command(e, state, speed[i])
        return e, u1, u2

    for i in range(len(t)):
        e, u1, u2 = inputs(i, r, p)
        tip[i], error[i], u1_peak = p, np.linalg.norm(e), max(u1_peak, float(u1))
        if i + 1 == len(t):
            break
        _, v1, v2 = inputs(i + 1, *propagate(r, p, u1, u2, k, h))
        r, p = propagate(r, p, 0.5 * (u1 + v1), 0.5 * (u2 + v2), k, h)
    return TrackingResult(t, tip, p_d, error, spiral.curvature(t) / k,
                          float(error_bound(lambda1, lambda2, k)), u1_peak)
