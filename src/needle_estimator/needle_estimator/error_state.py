"""
The filter's error state on SE(3): ordering, injection, linearised motion.

Ordering of the 6-vector ``x`` (and of every 6x6 covariance here)::

    x = [dp_x, dp_y, dp_z, dphi_x, dphi_y, dphi_z]
    dp   = p_true - p_est              position error in needle_base [m]
    dphi = log(R_est^T R_true)         rotation error in needle_tip [rad]

so ``R_true = R_est exp(hat(dphi))`` and ``p_true = p_est + dp``.  ``dphi_x``
and ``dphi_y`` tilt the tangent (the tracker sees them); ``dphi_z`` is the roll
about the needle axis (the tracker does not see it).

Optional states follow, in this order (``Layout``): the windup ``dw = w_true -
w_est`` [rad], the twist base angle minus tip angle (windup.py), its limit at
100 mm ``dc`` [rad], then the curvature ``dk = k_true - k_est`` [1/m] of model
(1).  All are plain scalars: they are injected by addition.

Process noise ``n = [n_rho, n_phi]`` perturbs the tip at the end of a step in
its own frame, ``g_true <- g_true (exp(hat(n_phi)), n_rho)``.
"""
from dataclasses import dataclass

from needle_model.so3 import exp_so3, hat, log_so3
import numpy as np
from scipy.linalg import expm

POSITION = slice(0, 3)
ROTATION = slice(3, 6)
POSE = slice(0, 6)


@dataclass(frozen=True)
class Layout:
    """Which optional states the error state has, and their indices (None: absent)."""

    windup: bool = False
    curvature: bool = False
    limit: bool = False          # the windup's limit, with the windup

    @property
    def dim(self):
        return 6 + self.windup + self.limit + self.curvature

    @property
    def w(self):
        return 6 if self.windup else None

    @property
    def c(self):
        return 6 + self.windup if self.limit else None

    @property
    def k(self):
        return 6 + self.windup + self.limit if self.curvature else None


def pose_error(r_est, p_est, r_true, p_true):
    """Error-state vector ``x`` taking the estimate to the truth (broadcasts)."""
    r_est = np.asarray(r_est, dtype=float)
    dphi = log_so3(np.swapaxes(r_est, -1, -2) @ r_true)
    return np.concatenate([np.asarray(p_true) - p_est, dphi], axis=-1)


def inject(r, p, dx):
    """Apply the error ``dx`` to the nominal pose: ``(R exp(dphi), p + dp)``."""
    return r @ exp_so3(dx[ROTATION]), p + dx[POSITION]


def reset_jacobian(dx):
    """
    Jacobian of the error after injecting ``dx`` w.r.t. the error before.

    ``log(exp(-d) exp(d + e)) ~ (I - hat(d)/2) e`` for the rotation block.
    """
    g = np.eye(6)
    g[ROTATION, ROTATION] -= 0.5 * hat(dx[ROTATION])
    return g


def transition(r, r_new, dp):
    """
    Error transition over a step ``(R, p) -> (R_new, p + dp)`` of model (1).

    With ``R_new = R R*`` and ``dp = R p*``: ``dp' = dp - R hat(p*) dphi
    = dp - hat(dp) R dphi`` and ``dphi' = R*^T dphi = R_new^T R dphi``.
    """
    f = np.eye(6)
    f[POSITION, ROTATION] = -hat(dp) @ r
    f[ROTATION, ROTATION] = r_new.T @ r
    return f


def noise_jacobian(r_new):
    """Map the tip-frame noise ``[n_rho, n_phi]`` into the error state."""
    g = np.eye(6)
    g[POSITION, POSITION] = r_new
    return g


def twist_jacobian(r_new, u1, u2, k, t):
    """
    Pose error at the end of a step of model (1) per change of its body twist.

    Column ``j`` is the error state after changing twist component ``j``
    (``[v, w]``, eq. (1)) by ``1 / t``, the rest exact: with ``xi`` the twist,
    ``exp(t (xi + d)) = exp(t xi) exp(hat(J_r t d))`` to first order, ``J_r =
    int_0^1 exp(-s ad(t xi)) ds``, the upper right block of ``exp([[-ad, I],
    [0, 0]])``; the tip-frame error ``J_r t d`` maps like the noise.
    """
    w = hat([k * u1 * t, 0.0, u2 * t])
    ad = np.zeros((12, 12))
    ad[:3, :3] = ad[3:6, 3:6] = -w
    ad[:3, 3:6] = -hat([0.0, 0.0, u1 * t])
    ad[:6, 6:] = np.eye(6)
    return noise_jacobian(r_new) @ expm(ad)[:6, 6:]


def step_jacobians(layout, r, r_new, dp, step, held=1.0, by_limit=0.0):
    """
    ``F`` and ``G`` of a step ``(R, p) -> (R_new, p + dp)`` of model (1) with ``layout``'s states.

    ``step`` is ``(u1, u2, k, t)`` as integrated, u2 the tip's.  ``G`` maps the
    noise ``[n_rho, n_phi, (n_w), (n_k)]``.  The part of a twist error that
    the step does not keep (``held``, windup.py) turns the tip about z, as
    does the twist ``by_limit`` per error of its limit, against it; a
    curvature error turns it about x by ``dk u1 t`` (eq. (1)); the twist's walk
    ``n_w`` turns the tip against it.
    """
    f, g = transition(r, r_new, dp), noise_jacobian(r_new)
    if layout.dim == 6:
        return f, g
    u1, _, _, t = step
    by_twist = twist_jacobian(r_new, *step)
    f_full, g_full = np.eye(layout.dim), np.eye(layout.dim)
    f_full[POSE, POSE], g_full[POSE, POSE] = f, g
    if layout.windup:
        f_full[POSE, layout.w] = (1.0 - held) * by_twist[:, 5]
        f_full[layout.w, layout.w] = held
        g_full[POSE, layout.w] = -by_twist[:, 5]
    if layout.limit:
        f_full[layout.w, layout.c] = by_limit
        f_full[POSE, layout.c] = -by_limit * by_twist[:, 5]
    if layout.curvature:
        f_full[POSE, layout.k] = u1 * t * by_twist[:, 3]
    return f_full, g_full
