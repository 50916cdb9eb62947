"""
Curvature k from tip positions of an insertion without rotation (Sec. IX-A).

Without axial rotation model (1) traces a circle of radius 1/k.  As in the
paper: a least-squares plane through the points (SVD), then a circle through
their projections onto it: the algebraic (Kasa) fit as the start, refined by
the geometric fit (orthogonal distances, scipy least_squares).
"""
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares


@dataclass(frozen=True)
class CurvatureFit:
    curvature: float        # 1/m
    radius: float           # m
    center: np.ndarray      # (3,) m, the circle's centre in the points' frame
    normal: np.ndarray      # (3,) unit normal of the plane
    rms_residual: float     # m, RMS 3-D distance of the points from the circle
    plane_rms: float        # m, RMS distance of the points from the plane


def fit_plane(points):
    """Centroid, in-plane basis (2, 3) and unit normal of the least-squares plane."""
    centroid = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centroid)
    return centroid, vt[:2], vt[2]


def fit_circle(xy):
    """Centre (2,) and radius of the circle best fitting 2-D points (Kasa, then geometric)."""
    a = np.column_stack([xy, np.ones(len(xy))])
    (d, e, f), *_ = np.linalg.lstsq(a, -(xy ** 2).sum(axis=1), rcond=None)
    center = -0.5 * np.array([d, e])
    radius = np.sqrt(center @ center - f)
    fit = least_squares(lambda c: np.linalg.norm(xy - c[:2], axis=1) - c[2],
                        np.append(center, radius), method='lm')
    return fit.x[:2], abs(fit.x[2])


def calibrate_curvature(points):
    """Fit plane then circle to ``points`` (N, 3) [m]; k = 1 / radius."""
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) < 3:
        raise ValueError('need at least 3 points of shape (N, 3)')
    centroid, basis, normal = fit_plane(points)
    local = points - centroid
    xy = local @ basis.T
    height = local @ normal
    center, radius = fit_circle(xy)
    in_plane = np.linalg.norm(xy - center, axis=1) - radius
    return CurvatureFit(curvature=1.0 / radius, radius=radius,
                        center=centroid + center @ basis, normal=normal,
                        rms_residual=float(np.sqrt(np.mean(in_plane ** 2 + height ** 2))),
                        plane_rms=float(np.sqrt(np.mean(height ** 2))))
