"""Model (1): the closed form against the paper's eq. (8) and numerical integration."""
from needle_model.so3 import exp_so3, hat, log_so3, matrix_from_quat, quat_from_matrix
from needle_model.unicycle import (
    error_rate, propagate, propagate_error, relative_motion, tip_error)
import numpy as np
import pytest


def paper_closed_form(u1, u2, k, t):
    """Eq. (8)-(9) exactly as printed (valid for q != 0)."""
    q = np.sqrt(k * k * u1 * u1 + u2 * u2)
    s, c = np.sin(q * t), np.cos(q * t)
    v = c - 1
    p = np.array([-k * u1 ** 2 * u2 * (s - q * t),
                  k * u1 ** 2 * q * v,
                  k ** 2 * u1 ** 3 * s + u2 ** 2 * u1 * q * t]) / q ** 3
    r = np.array([[q * q + u2 * u2 * v, -u2 * q * s, -k * u1 * u2 * v],
                  [u2 * q * s, q * q * c, -k * u1 * q * s],
                  [-k * u1 * u2 * v, k * u1 * q * s, q * q + k * k * u1 * u1 * v]]) / q ** 2
    return r, p


def rk4_model(r, p, u1, u2, k, t, steps):
    """Fine RK4 integration of (1), re-orthonormalised at the end."""
    w = np.array([k * u1, 0.0, u2])
    vb = np.array([0.0, 0.0, u1])
    h = t / steps

    def f(state):
        rr = state[:9].reshape(3, 3)
        return np.concatenate([(rr @ hat(w)).ravel(), rr @ vb])

    x = np.concatenate([r.ravel(), p])
    for _ in range(steps):
        k1 = f(x)
        k2 = f(x + h / 2 * k1)
        k3 = f(x + h / 2 * k2)
        k4 = f(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    u, _, vt = np.linalg.svd(x[:9].reshape(3, 3))
    return u @ vt, x[9:]


def test_matches_paper_eq8():
    rng = np.random.default_rng(1)
    for _ in range(200):
        u1, u2, k, t = (rng.uniform(0, 0.02), rng.uniform(-7, 7), rng.uniform(1, 20),
                        rng.uniform(0, 5))
        r_star, p_star = relative_motion(u1, u2, k, t)
        r_ref, p_ref = paper_closed_form(u1, u2, k, t)
        assert np.allclose(r_star, r_ref, atol=1e-12)
        assert np.allclose(p_star, p_ref, atol=1e-12)


def test_closed_form_equals_fine_integration_to_1e9_m():
    rng = np.random.default_rng(2)
    worst = 0.0
    for _ in range(30):
        r0 = exp_so3(rng.normal(size=3))
        p0 = rng.normal(scale=0.05, size=3)
        u1, u2, k, t = (rng.uniform(0, 0.01), rng.uniform(-6.3, 6.3), rng.uniform(1, 20),
                        rng.uniform(0.1, 2))
        r1, p1 = propagate(r0, p0, u1, u2, k, t)
        r2, p2 = rk4_model(r0, p0, u1, u2, k, t, steps=4000)
        worst = max(worst, np.abs(p1 - p2).max())
        assert np.allclose(r1, r2, atol=1e-9)
    assert worst < 1e-9


def test_degenerate_inputs():
    r, p = propagate(np.eye(3), np.zeros(3), 0.01, 0.0, 0.0, 2.0)   # straight, q = 0
    assert np.allclose(p, [0, 0, 0.02]) and np.allclose(r, np.eye(3))
    r, p = propagate(np.eye(3), np.zeros(3), 0.0, 1.0, 10.0, np.pi / 2)  # pure spin
    assert np.allclose(p, 0) and np.allclose(r @ [1, 0, 0], [0, 1, 0])


def test_bends_towards_minus_y():
    """Fig. 1: with no rotation the tip curves towards its -y axis on a circle of radius 1/k."""
    k = 1 / 0.128
    _, p = propagate(np.eye(3), np.zeros(3), 0.005, 0.0, k, np.pi / (2 * k) / 0.005)
    assert np.allclose(p, [0, -1 / k, 1 / k], atol=1e-12)


def test_error_dynamics_and_propagation_agree():
    rng = np.random.default_rng(3)
    r0 = exp_so3(rng.normal(size=3))
    p0 = rng.normal(scale=0.02, size=3)
    pd = rng.normal(scale=0.05, size=3)
    u1, u2, k, t = 0.005, 2.0, 8.0, 0.7
    r1, p1 = propagate(r0, p0, u1, u2, k, t)
    e0 = tip_error(r0, p0, pd)
    assert np.allclose(propagate_error(e0, u1, u2, k, t), tip_error(r1, p1, pd), atol=1e-12)
    h = 1e-6
    numeric = (tip_error(*propagate(r0, p0, u1, u2, k, h), pd) - e0) / h
    assert np.allclose(numeric, error_rate(e0, u1, u2, k), atol=1e-6)


@pytest.mark.parametrize('angle', [0.0, 1e-9, 0.3, 2.0, np.pi - 1e-7, np.pi])
def test_so3_round_trips(angle):
    rng = np.random.default_rng(4)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    r = exp_so3(axis * angle)
    assert np.allclose(exp_so3(log_so3(r)), r, atol=1e-9)
    assert np.allclose(matrix_from_quat(quat_from_matrix(r)), r, atol=1e-12)


def test_batched():
    """A batch and each of its needles alone (the float path) give the same motion."""
    rng = np.random.default_rng(5)
    n = 7
    r0 = exp_so3(rng.normal(size=(n, 3)))
    p0 = rng.normal(size=(n, 3))
    u1, u2, k = rng.uniform(0, 0.01, n), rng.uniform(-6, 6, n), rng.uniform(1, 20, n)
    u1[0], u2[1] = 0.0, 0.0                     # pure rotation, pure insertion
    u1[2], u2[2] = 1e-9, 1e-7                   # an angle below the Taylor switch (1e-6)
    rb, pb = propagate(r0, p0, u1, u2, k, 0.3)
    for i in range(n):
        ri, pi = propagate(r0[i], p0[i], u1[i], u2[i], k[i], 0.3)
        assert np.allclose(rb[i], ri, rtol=0, atol=1e-15) and np.allclose(pb[i], pi, rtol=0,
                                                                          atol=1e-15)


@pytest.mark.parametrize('angle', [0.0, 1e-9, 5e-7, 2e-6, 0.3, 2.0, np.pi - 1e-7, np.pi])
def test_one_rotation_and_a_batch_agree(angle):
    """exp, log, hat and the quaternions of one rotation (floats) equal the batched results."""
    rng = np.random.default_rng(6)
    axes = rng.normal(size=(20, 3))
    phis = axes / np.linalg.norm(axes, axis=-1, keepdims=True) * angle
    rs = exp_so3(phis)
    quats = quat_from_matrix(rs)
    scaled = quats * rng.uniform(0.5, 2.0, (20, 1))        # matrix_from_quat normalises
    for phi, r, q, s, rb, mb, hb, lb in zip(phis, rs, quats, scaled, exp_so3(phis),
                                            matrix_from_quat(scaled), hat(phis), log_so3(rs)):
        assert np.allclose(exp_so3(phi), rb, rtol=0, atol=1e-15)
        assert np.allclose(quat_from_matrix(r), q, rtol=0, atol=1e-15) and q[3] >= 0
        assert np.allclose(matrix_from_quat(s), mb, rtol=0, atol=1e-15)
        assert np.array_equal(hat(phi), hb)
        assert np.allclose(log_so3(r), lb, rtol=0, atol=1e-12)


def test_error_coefficients_match_propagation():
    """Eq. (10) with the Appendix's coefficients equals the exact propagation (7)."""
    from needle_model.unicycle import error_coefficients
    rng = np.random.default_rng(6)
    n = 50
    e0 = rng.normal(scale=0.05, size=(n, 3))
    u1, u2, k = rng.uniform(1e-3, 0.02, n), rng.uniform(-20, 20, n), rng.uniform(1, 20, n)
    u2[:5] = 0.0                                      # the circular phase, u2 = 0
    t = rng.uniform(0, 30, (n, 4))
    q, a, b, c, d = error_coefficients(e0, u1, u2, k)
    qt = (q[:, None] * t)[..., None]
    closed = (a[:, None] * np.sin(qt) + b[:, None] * np.cos(qt) + c[:, None] * t[..., None]
              + d[:, None])
    exact = propagate_error(e0[:, None], u1[:, None], u2[:, None], k[:, None], t)
    assert np.allclose(closed, exact, atol=1e-12)


@pytest.mark.parametrize('bad', [np.inf, -np.inf, np.nan])
def test_non_finite_input_gives_nan_on_both_paths(bad):
    """No exception on the float path (math.sin(inf) would raise): the batch's NaNs."""
    with np.errstate(all='ignore'):
        for one, batch in [(exp_so3([bad, 0.0, 0.0]), exp_so3([[bad, 0.0, 0.0]])[0]),
                           (matrix_from_quat([0.0, 0.0, 0.0, 0.0]),
                            matrix_from_quat([[0.0, 0.0, 0.0, 0.0]])[0]),
                           (matrix_from_quat([bad, 0.0, 0.0, 1.0]),
                            matrix_from_quat([[bad, 0.0, 0.0, 1.0]])[0]),
                           (propagate(np.eye(3), np.zeros(3), bad, 0.0, 7.8, 0.01)[1],
                            propagate(np.eye(3)[None], np.zeros((1, 3)), [bad], [0.0],
                                      [7.8], 0.01)[1][0])]:
            assert np.isnan(one).any()
            np.testing.assert_array_equal(one, batch)       # NaN where the batch has NaN
