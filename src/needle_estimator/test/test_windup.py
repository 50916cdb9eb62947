"""The play operator of the torsional windup and its depth-dependent limit."""
from needle_estimator.windup import wind, windup_limit
import numpy as np

LIMIT = 0.4


def test_the_limit_grows_with_the_inserted_length():
    assert np.isclose(windup_limit(np.radians(45.0), 0.1), np.radians(45.0))
    assert np.isclose(windup_limit(np.radians(45.0), 0.05), np.radians(22.5))
    assert windup_limit(1.0, 0.0) == 0.0 and windup_limit(1.0, -0.01) == 0.0


def test_friction_holds_the_tip_within_the_limit():
    assert wind(0.1, 0.25, LIMIT) == (0.35, 1.0, 0.0, 0.0)
    assert wind(-0.1, -0.25, LIMIT) == (-0.35, 1.0, 0.0, 0.0)


def test_past_the_limit_the_twist_stays_at_it():
    assert wind(0.3, 0.25, LIMIT) == (LIMIT, 0.0, 1.0, 0.0)      # the twist moves with the limit
    assert wind(-0.3, -0.25, LIMIT) == (-LIMIT, 0.0, -1.0, 0.0)


def test_a_reversal_winds_through_twice_the_limit_before_the_tip_turns():
    w, turned = LIMIT, 0.0
    for _ in range(100):                       # the base turns back by 1 rad in steps
        w_new, *_ = wind(w, -0.01, LIMIT)
        turned += -0.01 - (w_new - w)          # the tip turns by the base's turn less the twist's
        w = w_new
    assert np.isclose(w, -LIMIT) and np.isclose(turned, -(1.0 - 2 * LIMIT))


def test_with_stick_slip_the_tip_follows_at_the_mean_twist_and_forgets_its_error():
    """Slip ratio 0.5: the sawtooth between 0.5 and 1 of the limit, taken at its mean."""
    w, kept, by_limit, variance = wind(0.29, 0.02, LIMIT, slip_ratio=0.5)    # 0.01 past 0.3
    assert np.isclose(w, 0.75 * LIMIT) and np.isclose(kept, np.exp(-0.01 / (0.5 * LIMIT)))
    assert np.isclose(by_limit, 0.75 * (1 - kept))
    assert np.isclose(variance, (0.5 * LIMIT) ** 2 / 12 * (1 - kept ** 2))
    _, kept_far, _, variance_far = wind(0.29, 2.0, LIMIT, slip_ratio=0.5)   # many slips
    assert kept_far < 1e-3 and np.isclose(variance_far, (0.5 * LIMIT) ** 2 / 12)
    assert wind(0.1, 0.19, LIMIT, slip_ratio=0.5) == (0.1 + 0.19, 1.0, 0.0, 0.0)  # below 0.3
