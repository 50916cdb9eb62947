"""The 5-DOF residual: its Jacobian, its blindness to roll, its validity checks."""
from needle_estimator.error_state import inject
from needle_estimator.measurement import JACOBIAN, residual, tilt, TrackerSample
from needle_model.so3 import exp_so3, rot_z
import numpy as np
import pytest


def test_jacobian_matches_finite_differences():
    """Moving the estimate by dx changes the residual by -H dx."""
    rng = np.random.default_rng(1)
    r, p = exp_so3(rng.normal(size=3)), rng.normal(size=3)
    sample = TrackerSample(0.0, p, r[:, 2])
    h = 1e-6
    numeric = np.column_stack([(residual(*inject(r, p, h * step), sample)
                                - residual(*inject(r, p, -h * step), sample)) / (2 * h)
                               for step in np.eye(6)])
    assert np.allclose(numeric, -JACOBIAN, atol=1e-8)


def test_residual_of_the_true_pose_is_minus_the_error():
    """The residual y = z - h(estimate) = H (truth - estimate) to first order."""
    rng = np.random.default_rng(2)
    r, p = exp_so3(rng.normal(size=3)), rng.normal(size=3)
    dx = rng.normal(size=6) * 1e-6
    r_true, p_true = inject(r, p, dx)
    y = residual(r, p, TrackerSample(0.0, p_true, r_true[:, 2]))
    assert np.allclose(y, JACOBIAN @ dx, atol=1e-11)


def test_roll_is_invisible():
    rng = np.random.default_rng(3)
    r, p = exp_so3(rng.normal(size=3)), rng.normal(size=3)
    sample = TrackerSample(0.0, p + 1e-3, r @ exp_so3([0.01, 0.02, 0])[:, 2])
    for roll in np.linspace(-np.pi, np.pi, 7):
        assert np.allclose(residual(r @ rot_z(roll), p, sample)[:3], residual(r, p, sample)[:3])
        assert np.isclose(np.linalg.norm(residual(r @ rot_z(roll), p, sample)[3:]),
                          np.linalg.norm(residual(r, p, sample)[3:]))
    assert np.allclose(residual(r, p, TrackerSample(0.0, p, r[:, 2]))[3:], 0.0)


@pytest.mark.parametrize('angle', [1e-9, 0.3, 2.0, np.pi - 1e-6])
def test_tilt_is_the_angle_between_tangents(angle):
    r = exp_so3([0.4, -1.0, 2.0])
    tangent = r @ exp_so3([angle * 0.6, angle * 0.8, 0.0])[:, 2]
    assert np.allclose(tilt(r, tangent), [angle * 0.6, angle * 0.8], atol=1e-6)
    assert np.isclose(np.linalg.norm(tilt(r, -r[:, 2])), np.pi)
    assert np.allclose(tilt(np.eye(3), [0, 0, -1.0]), [np.pi, 0.0])


def test_usable():
    good = TrackerSample(0.0, np.zeros(3), np.array([0, 0, 2.0]))
    assert good.usable()
    assert not TrackerSample(0.0, np.array([np.nan, 0, 0]), good.tangent).usable()
    assert not TrackerSample(0.0, good.position, np.zeros(3)).usable()
    assert not TrackerSample(0.0, good.position, good.tangent, visible=False).usable()
