"""
The error bound beta_1 of eq. (14) and its inverse (Sec. V-F, VII).

With ``lambda_bar = lambda2 / (k lambda1)`` and ``q_bar = sqrt(1 + lambda_bar^2)``,
law (5) on model (1) ends (at ``e_z = 0``) with ``k ||e|| <= beta_1(lambda_bar)``
for targets satisfying (6). The bound needs ``lambda2 / lambda1 > k``, i.e.
``lambda_bar > 1``; below it no bound is guaranteed and beta_1 is reported as inf.
"""
import numpy as np


def lambda_bar(lambda1, lambda2, k):
    """Dimensionless rotation/insertion ratio ``lambda2 / (k lambda1)``."""
    lambda1, lambda2, k = (np.asarray(x, dtype=float) for x in (lambda1, lambda2, k))
    return lambda2 / (k * lambda1)


def beta1(lam):
    """Dimensionless bound (14) on the final ``k ||e||``; inf where ``lam <= 1``."""
    lam = np.asarray(lam, dtype=float)
    valid = lam > 1
    x = np.where(valid, lam, 2.0)
    q3 = (1 + x * x) ** 1.5
    value = x / q3 + (4 * np.pi * x ** 3 + 2 * x) / (q3 * (x * x - 1))
    return np.where(valid, value, np.inf)


def error_bound(lambda1, lambda2, k):
    """Bound on the final tip error ``beta_1 / k`` [m]; inf if ``lambda2/lambda1 <= k``."""
    return beta1(lambda_bar(lambda1, lambda2, k)) / np.asarray(k, dtype=float)


def min_lambda_bar(accuracy):
    """
    Smallest ``lambda_bar`` with ``beta_1 <= accuracy`` (dimensionless ``k ||e||``).

    beta_1 falls monotonically from inf at lambda_bar = 1 to 0, roughly as
    ``(1 + 4 pi) / lambda_bar^2``, so the smallest such lambda_bar is where it equals the accuracy.
    """
    if not accuracy > 0:
        raise ValueError(f'accuracy must be > 0, got {accuracy}')
    lo, hi = 1.0, 2.0 + np.sqrt((1 + 4 * np.pi) / accuracy)     # beta_1(hi) < accuracy
    for _ in range(200):                                          # bisection to machine precision
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if beta1(mid) > accuracy else (lo, mid)
    return hi


def min_lambda2(accuracy, lambda1, k):
    """Smallest rotation speed [rad/s] guaranteeing final error <= ``accuracy`` [m]."""
    return min_lambda_bar(k * accuracy) * k * lambda1
