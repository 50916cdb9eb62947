"""
The filter's error state on SE(3): ordering, injection, linearised motion.

Ordering of the 6-vector ``x`` (and of every 6x6 covariance here)::

    x = [dp_x, dp_y, dp_z, dphi_x, dphi_y, dphi_z]
    dp   = p_true - p_est              position error in needle_base [m]
    dphi = log(R_est^T R_true)         rotation error in needle_tip [rad]

so ``R_true = R_est exp(hat(dphi))`` and ``p_true = p_est + dp``.  ``dphi_x``
and ``dphi_y`` tilt the tangent (the tracker sees them); ``dphi_z`` is the roll
about the needle axis (the tracker does not see it).

Process noise ``n = [n_rho, n_phi]`` perturbs the tip at the end of a step in
its own frame, ``g_true <- g_true (exp(hat(n_phi)), n_rho)``.
"""
from needle_model.so3 import exp_so3, hat, log_so3
import numpy as np

POSITION = slice(0, 3)
ROTATION = slice(3, 6)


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
