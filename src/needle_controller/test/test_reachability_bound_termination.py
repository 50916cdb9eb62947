"""Reachability (6) and the alignment turn, the error bound (14) and its inverse, termination."""
from needle_controller.closed_loop import fixed_target, simulate
from needle_controller.error_bound import beta1, error_bound, min_lambda2, min_lambda_bar
from needle_controller.laws import SlidingModeLaw
from needle_controller.reachability import (
    alignment_turn, check_target, clearance, ideal_insertion_length, Refusal, torus_condition,
    torus_excess)
from needle_controller.sliding_surface import sigma
from needle_controller.termination import Stop, StopCriteria
from needle_model.unicycle import propagate_error
import numpy as np
import pytest

LAW19 = SlidingModeLaw(0.005, 2 * np.pi, np.radians(10))     # Sec. IX-B parameters
K = 1 / 0.128


def test_all_paper_targets_satisfy_the_torus_condition(paper_targets):
    targets, k = paper_targets
    assert torus_condition(targets, k).all()
    assert all(check_target(e, kk).ok for e, kk in zip(targets, k))


@pytest.mark.parametrize('e, depth, refusal, text', [
    ([0.0, -0.03, 0.005], np.inf, Refusal.INSIDE_TORUS, 'inside the torus'),
    ([0.01, 0.0, -0.002], np.inf, Refusal.BEHIND_TIP, 'e_z = -2.000 mm'),
    ([0.0, 0.0, 0.0], np.inf, Refusal.BEHIND_TIP, 'e_z = 0.000 mm'),
    ([np.nan, 0.0, 0.05], np.inf, Refusal.NOT_FINITE, 'nan'),
    ([0.0, np.inf, 0.05], np.inf, Refusal.NOT_FINITE, 'inf'),
    ([0.0, 0.0, 0.085], 0.080, Refusal.BEYOND_DEPTH, '85.0 mm of insertion'),
])
def test_refusals_name_the_reason_and_value(e, depth, refusal, text):
    result = check_target(np.array(e), 1 / 0.128, depth_limit=depth)
    assert not result.ok and result.refusal is refusal and text in result.message


def test_torus_boundary_and_ideal_insertion_length():
    r = 0.128
    assert torus_condition([0.0, -r, r], 1 / r)                    # on the torus surface
    assert not torus_condition([0.0, -r, r * 0.99], 1 / r)
    assert ideal_insertion_length([0, 0, 0.085], 1 / r) == pytest.approx(0.085)
    assert ideal_insertion_length([0, -r, r], 1 / r) == pytest.approx(np.pi / 2 * r)
    # arc of angle phi then tangent of length l, built forwards, measured back
    phi, line = 0.7, 0.05
    arc_end = np.array([r * (1 - np.cos(phi)), r * np.sin(phi)])
    lateral, forward = arc_end + line * np.array([np.sin(phi), np.cos(phi)])
    e = np.array([lateral * np.cos(1.0), -lateral * np.sin(1.0), forward])
    assert ideal_insertion_length(e, 1 / r) == pytest.approx(r * phi + line, rel=1e-12)
    assert check_target(e, 1 / r, depth_limit=r * phi + line + 1e-6).ok


def test_torus_excess_falls_only_while_the_bevel_points_off_the_target():
    """``dF/dt = -2 u1 e_z (1 - cos sigma)`` along model (3): constant on the manifold."""
    e0 = np.array([0.01, 0.03, 0.08])
    t = np.linspace(0.0, 2.0, 2001)
    e = propagate_error(e0, 0.005, 2 * np.pi, K, t)
    turning = torus_excess(e, K)
    assert np.all(np.diff(turning) <= 1e-18) and turning[-1] < turning[0]
    expected = -2 * 0.005 * e[:, 2] * (1 - np.cos(sigma(e)))
    assert np.allclose(np.gradient(turning, t)[1:-1], expected[1:-1], rtol=1e-3,
                       atol=1e-3 * np.abs(expected).max())
    on_manifold = np.array([0.0, -0.03, 0.08])                   # sigma = 0, u2 = 0
    sliding = torus_excess(propagate_error(on_manifold, 0.005, 0.0, K, t), K)
    assert np.allclose(sliding, sliding[0], rtol=0, atol=1e-15)


@pytest.mark.parametrize('e', [[0.02, -0.02, 0.085], [0.0, 0.02, 0.085], [-0.012, 0.004, 0.03],
                               [0.0025, 0.0144, 0.06]])
def test_alignment_turn_is_the_sampled_law_19_turn(e):
    e = np.array(e)
    turn = alignment_turn(e, K, LAW19)
    res = simulate(LAW19, K, np.eye(3), np.zeros(3), fixed_target(e), duration=turn.duration + 0.1,
                   rate=10_000.0, record=True)
    h = res.history
    first = np.argmax(np.abs(sigma(h.e)) <= LAW19.epsilon)
    assert h.t[first] == pytest.approx(turn.duration, abs=2e-4)
    # one 0.1 ms update later: 0.5 um of insertion (the rotation moves e_x, not |e_xy|, e_z, F)
    assert np.hypot(*h.e[first, :2]) == pytest.approx(np.hypot(*turn.e[:2]), abs=1e-6)
    assert h.e[first, 2] == pytest.approx(turn.e[2], abs=1e-6)
    assert clearance(torus_excess(h.e[first], K), K) == pytest.approx(
        clearance(torus_excess(turn.e, K), K), abs=1e-6)
    assert turn.insertion == pytest.approx(LAW19.lambda1 * turn.duration)
    assert turn.angle == pytest.approx(np.abs(h.theta[first]), abs=LAW19.lambda2 * 2e-4)


def test_a_target_the_turn_carries_inside_the_torus_is_refused_with_the_figures():
    e = np.array([0.0025, 0.0144, 0.06])
    assert torus_condition(e, K) and check_target(e, K).ok          # (6) at t = 0 holds
    result = check_target(e, K, law=LAW19)
    assert result.refusal is Refusal.LOST_IN_TURN
    for words in ('alignment turn of 163 deg (0.45 s, 2.3 mm of insertion)', 'inside the torus',
                  '0.770 mm inside its surface (it starts 0.281 mm outside)'):
        assert words in result.message, result.message
    passed = check_target(np.array([0.0, 0.0, 0.002]), K, law=LAW19)
    assert passed.refusal is Refusal.LOST_IN_TURN and 'passes target' in passed.message
    # a target far outside keeps (6) through the turn; the insertion counts the turn's
    far = check_target(np.array([0.0, 0.02, 0.085]), K, law=LAW19)
    turn = alignment_turn(np.array([0.0, 0.02, 0.085]), K, LAW19)
    assert far.ok and far.insertion_needed == pytest.approx(
        turn.insertion + ideal_insertion_length(turn.e, K))


def test_beta1_formula_validity_and_monotonicity():
    lam = 10.0
    q = np.sqrt(1 + lam ** 2)
    expected = lam / q ** 3 + (4 * np.pi * lam ** 3 + 2 * lam) / (q ** 3 * (lam ** 2 - 1))
    assert beta1(lam) == pytest.approx(expected)
    assert np.isinf(beta1(1.0)) and np.isinf(beta1(0.5))        # needs lambda2/lambda1 > k
    grid = np.geomspace(1 + 1e-6, 1e4, 10000)
    assert np.all(np.diff(beta1(grid)) < 0)
    assert error_bound(0.005, 2 * np.pi, 10.0) == pytest.approx(beta1(2 * np.pi / 0.05) / 10)


def test_bound_inverse_k10_submillimetre_needs_lambda_bar_about_40():
    """Sec. VII: k = 10 /m, lambda_bar >= 40 guarantees sub-millimetre accuracy."""
    needed = min_lambda_bar(10.0 * 1e-3)
    assert 35 < needed <= 40 and beta1(needed) == pytest.approx(0.01)
    assert error_bound(0.01, 40 * 10 * 0.01, 10.0) < 1e-3
    lambda2 = min_lambda2(1e-3, 0.01, 10.0)
    assert lambda2 == pytest.approx(needed * 10 * 0.01)
    assert error_bound(0.01, lambda2, 10.0) == pytest.approx(1e-3)
    with pytest.raises(ValueError):
        min_lambda_bar(0.0)


def test_termination_reasons_and_priority():
    c = StopCriteria(tolerance=0.5e-3, depth_limit=0.1)
    e = np.array([[0, 0, 0.01], [0, 0.002, -1e-4], [0.0001, 0, 0.0002], [0, 0, 0.01],
                  [np.nan, 0, 0.01], [0.001, 0, -1e-4]])
    depth = np.array([0.05, 0.05, 0.05, 0.1, 0.05, 0.2])
    expected = [Stop.RUNNING, Stop.PASSED, Stop.REACHED, Stop.DEPTH_LIMIT, Stop.INVALID_ERROR,
                Stop.PASSED]
    assert [Stop(int(x)) for x in c.check(e, depth)] == expected
    tracking = StopCriteria(stop_when_passed=False)
    assert Stop(int(tracking.check([0, 0, -0.01], 0.0))) is Stop.RUNNING
    with pytest.raises(ValueError):
        StopCriteria(depth_limit=0.0)
