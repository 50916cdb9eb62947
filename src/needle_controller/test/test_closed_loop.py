"""Ideal closed loop at 1 kHz on the paper's Table I/II targets; rotation limit (21); sensing."""
from needle_controller.bound_study import sample_cases
from needle_controller.closed_loop import fixed_target, simulate
from needle_controller.exact_sign_law import simulate_sign_law
from needle_controller.laws import RotationLimitedLaw, SlidingModeLaw
from needle_controller.reachability import ideal_insertion_length
from needle_controller.termination import Stop, StopCriteria
import numpy as np
import pytest

LAW19 = SlidingModeLaw(0.005, 2 * np.pi, np.radians(10))     # Sec. IX-B parameters


def start(n):
    return np.broadcast_to(np.eye(3), (n, 3, 3)), np.zeros((n, 3))


def test_table_targets_reached_within_0_05_mm_at_the_e_z_crossing(paper_targets):
    targets, k = paper_targets
    res = simulate(LAW19, k, *start(len(k)), fixed_target(targets), duration=40.0, rate=1000.0)
    error = np.linalg.norm(res.e, axis=-1)
    assert np.all(res.reason == Stop.PASSED)
    assert np.all(error < 0.05e-3), error * 1e3
    # stopped at the crossing, not at the update after it (up to lambda1 / rate = 5 um past)
    assert np.all(np.abs(res.e[:, 2]) < 1e-12), res.e[:, 2]
    assert np.allclose(res.depth, LAW19.lambda1 * res.t_stop, rtol=0, atol=1e-12)
    assert np.all(np.abs(res.t_stop * 1000 - np.round(res.t_stop * 1000)) > 1e-6)
    # the inserted length is at least that of the ideal Sec. IV path, and close to it
    ideal = ideal_insertion_length(targets, k)
    assert np.all(res.depth >= ideal - 1e-5) and np.all(res.depth < ideal * 1.02)


def test_rotation_limited_law_respects_theta_max_and_reaches_table_i(table_i):
    targets, k = table_i
    dt = 1e-3
    law = RotationLimitedLaw(LAW19, np.radians(270), np.radians(45))
    res = simulate(law, k, *start(len(targets)), fixed_target(targets), duration=40.0,
                   rate=1 / dt, record=True)
    assert np.all(res.theta_peak <= law.theta_max + LAW19.lambda2 * dt + 1e-12)
    assert np.all(np.abs(res.history.theta) <= law.theta_max + LAW19.lambda2 * dt + 1e-12)
    assert np.any(res.history.u2 == -LAW19.lambda2)              # the limit was actually used
    assert np.all(res.reason == Stop.PASSED)
    assert np.all(np.linalg.norm(res.e, axis=-1) < 0.2e-3)


def test_injected_sensing_bias_moves_the_final_tip_by_the_bias(table_i):
    bias = np.array([0.3e-3, -0.2e-3, 0.0])

    def sense(t, r, p):
        return r, p + bias

    targets, k = table_i
    target = targets[[0, 4]]
    res = simulate(LAW19, k, *start(2), fixed_target(target), duration=40.0, sense=sense)
    assert np.all(res.reason == Stop.PASSED)
    assert np.allclose(res.p, target - bias, atol=0.05e-3)


def test_depth_limit_stops_the_insertion(table_i):
    targets, k = table_i
    res = simulate(LAW19, k, *start(1), fixed_target(targets[:1]), duration=40.0,
                   criteria=StopCriteria(depth_limit=0.03))
    assert res.reason[0] == Stop.DEPTH_LIMIT and res.depth[0] == pytest.approx(0.03, abs=1e-12)


def test_event_exact_sign_law_matches_the_sampled_law_5():
    """The study's event-exact solution is the limit of the sampled-data law (5)."""
    rng = np.random.default_rng(5)
    k, e0, lam = sample_cases(6, rng)
    k[:] = 20.0
    lam = np.array([2.0, 4.0, 7.0, 12.0, 20.0, 30.0])
    e0[:, 1], e0[:, 2] = rng.uniform(-2, 0, 6) / k, rng.uniform(0, 2, 6) / k
    lambda1 = 0.05                                                # k lambda1 = 1 /s: short runs
    exact, _, _ = simulate_sign_law(e0, k, lambda1, lam * k * lambda1)
    res = simulate(SlidingModeLaw(lambda1, lam * k * lambda1), k, *start(6), fixed_target(e0),
                   duration=20.0, rate=4000.0)
    assert np.all(res.reason == Stop.PASSED)
    assert np.allclose(k * np.linalg.norm(res.e, axis=-1), k * np.linalg.norm(exact, axis=-1),
                       rtol=0.02, atol=2e-5)
