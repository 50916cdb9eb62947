"""Plane and circle fit of an insertion without rotation."""
from needle_estimator.curvature_calibration import calibrate_curvature
from needle_model.so3 import exp_so3
from needle_model.unicycle import propagate
import numpy as np
import pytest


def arc(k, length, n, rotation=np.eye(3), offset=np.zeros(3)):
    _, p = propagate(rotation, offset, 1.0, 0.0, k, np.linspace(0, length, n))
    return p


def test_exact_arc_in_any_plane():
    r = exp_so3(np.array([0.4, 2.5, -1.0]))
    p0 = np.array([0.1, -0.2, 0.3])
    fit = calibrate_curvature(arc(1 / 0.128, 0.08, 50, r, p0))
    assert np.isclose(fit.curvature, 1 / 0.128, rtol=1e-9) and fit.rms_residual < 1e-12
    assert np.isclose(abs(fit.normal @ r[:, 0]), 1.0)             # bending plane: tip y-z
    assert np.allclose(fit.center, p0 - 0.128 * r[:, 1], atol=1e-9)  # centre 1/k along tip -y


def test_noisy_arc_residual_is_the_noise():
    rng = np.random.default_rng(1)
    points = arc(1 / 0.4, 0.1, 2000) + rng.normal(scale=2.5e-4, size=(2000, 3))
    fit = calibrate_curvature(points)
    assert fit.curvature == pytest.approx(1 / 0.4, rel=0.05)               # liver: 40 cm
    assert fit.rms_residual == pytest.approx(np.sqrt(2) * 2.5e-4, rel=0.05)  # radial + normal
    assert fit.plane_rms == pytest.approx(2.5e-4, rel=0.05)


def test_rejects_too_few_points():
    with pytest.raises(ValueError):
        calibrate_curvature(np.zeros((2, 3)))
