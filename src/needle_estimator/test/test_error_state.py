"""The error state: injection inverts pose_error, and the transition matches the exact motion."""
from needle_estimator.error_state import (
    inject, Layout, noise_jacobian, pose_error, reset_jacobian, step_jacobians, transition)
from needle_estimator.windup import wind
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


def test_layout_orders_the_optional_states_after_the_pose():
    assert (Layout().dim, Layout().w, Layout().k) == (6, None, None)
    assert (Layout(windup=True).dim, Layout(windup=True).w) == (7, 6)
    assert (Layout(curvature=True).dim, Layout(curvature=True).k) == (7, 6)
    assert (Layout(True, True).dim, Layout(True, True).w, Layout(True, True).k) == (8, 6, 7)
    full = Layout(windup=True, curvature=True, limit=True)
    assert (full.dim, full.w, full.c, full.k) == (9, 6, 7, 8)


def test_without_optional_states_the_step_jacobians_are_the_pose_ones():
    rng = np.random.default_rng(4)
    r, p = random_pose(rng)
    r1, p1 = propagate(r, p, 0.005, 2.0, 7.8, 0.1)
    f, g = step_jacobians(Layout(), r, r1, p1 - p, (0.005, 2.0, 7.8, 0.1))
    assert np.array_equal(f, transition(r, r1, p1 - p)) and np.array_equal(g, noise_jacobian(r1))


def windup_step(r, p, w, k, u1, u2, dt, limit):
    """Model (1) with the tip turned by the base's turn less the twist's change (windup.py)."""
    w_new, held, by_limit, _ = wind(w, u2 * dt, limit)
    tip_u2 = u2 - (w_new - w) / dt
    return (*propagate(r, p, u1, tip_u2, k, dt), w_new, held, by_limit, tip_u2)


def test_transition_with_windup_and_curvature_matches_exact_propagation():
    """Errors of the pose, the twist, its limit and k pushed through the motion follow F."""
    rng = np.random.default_rng(5)
    layout, helds = Layout(windup=True, curvature=True, limit=True), set()
    for _ in range(40):
        r, p = random_pose(rng)
        u1, u2 = rng.uniform(0, 0.01), rng.uniform(-7, 7)
        k, dt, limit = rng.uniform(1, 20), rng.uniform(0.001, 0.5), rng.uniform(0, 0.5)
        w = rng.uniform(-limit, limit)
        r1, p1, w1, held, by_limit, tip_u2 = windup_step(r, p, w, k, u1, u2, dt, limit)
        helds.add(held)
        f, _ = step_jacobians(layout, r, r1, p1 - p, (u1, tip_u2, k, dt), held, by_limit)
        dx = rng.normal(size=9) * 1e-6
        rt, pt = inject(r, p, dx)
        rt1, pt1, wt1, *_ = windup_step(rt, pt, w + dx[6], k + dx[8], u1, u2, dt,
                                        limit + dx[7])
        moved = np.concatenate([pose_error(r1, p1, rt1, pt1), [wt1 - w1, dx[7], dx[8]]])
        assert np.allclose(moved, f @ dx, atol=1e-11)
    assert helds == {0.0, 1.0}                       # the tip held, and following


def test_twist_noise_turns_the_tip_against_the_twist():
    """A twist that grew by n more than modelled leaves the tip turned by n less."""
    rng = np.random.default_rng(6)
    r, p = random_pose(rng)
    u1, u2, k, dt, n = 0.005, 3.0, 7.8, 0.2, 1e-6
    r1, p1 = propagate(r, p, u1, u2, k, dt)
    _, g = step_jacobians(Layout(windup=True), r, r1, p1 - p, (u1, u2, k, dt))
    rn, pn = propagate(r, p, u1, u2 - n / dt, k, dt)
    assert np.allclose(np.append(pose_error(r1, p1, rn, pn), n), g[:, 6] * n, atol=1e-13)
