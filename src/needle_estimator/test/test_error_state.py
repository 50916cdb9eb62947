"""The error state: injection inverts pose_error, and the transition matches the exact motion."""
from needle_estimator.error_state import inject, pose_error, reset_jacobian, transition
from needle_model.so3 import exp_so3
from needle_model.unicycle import propagate
import numpy as np


def random_pose(rng):
    return exp_so3(rng.normal(size=3)), rng.normal(scale=0.05, size=3)


def test_inject_inverts_pose_error():
    rng = np.random.default_rng(1)
    r, p = random_pose(rng)
    dx = rng.normal(scale=0.3, size=6)
    assert np.allclose(pose_error(r, p, *inject(r, p, dx)), dx)


def test_transition_matches_exact_propagation():
    """Errors pushed through the closed form (7)-(9) follow F to first order, at any pose."""
    rng = np.random.default_rng(2)
    for _ in range(20):
        r, p = random_pose(rng)
        u1, u2 = rng.uniform(0, 0.01), rng.uniform(-7, 7)
        k, dt = rng.uniform(1, 20), rng.uniform(0.001, 0.5)
        r1, p1 = propagate(r, p, u1, u2, k, dt)
        f = transition(r, r1, p1 - p)
        dx = rng.normal(size=6) * 1e-6
        moved = pose_error(r1, p1, *propagate(*inject(r, p, dx), u1, u2, k, dt))
        assert np.allclose(moved, f @ dx, atol=1e-11)


def test_reset_jacobian_first_order():
    rng = np.random.default_rng(3)
    r, p = random_pose(rng)
    d = rng.normal(scale=0.1, size=6)                # the correction injected
    e = rng.normal(size=6) * 1e-6                    # the remaining error around it
    r_true, p_true = inject(r, p, d + e)
    after = pose_error(*inject(r, p, d), r_true, p_true)
    assert np.allclose(after, reset_jacobian(d) @ e, atol=1e-6 * 0.01)
