"""The play operator of the torsional windup and its depth-dependent limit."""
from needle_estimator.windup import wind, windup_limit
import numpy as np

LIMIT = 0.4


def test_the_limit_grows_with_the_inserted_length():
    assert np.isclose(windup_limit(np.radians(45.0), 0.1), np.radians(45.0))
    assert np.isclose(windup_limit(np.radians(45.0), 0.05), np.radians(22.5))
    assert windup_limit(1.0, 0.0) == 0.0 and windup_limit(1.0, -0.01) == 0.0


def test_friction_holds_the_tip_within_the_limit():
    assert wind(0.1, 0.25, LIMIT) == (0.35, 1.0)
    assert wind(-0.1, -0.25, LIMIT) == (-0.35, 1.0)


def test_past_the_limit_the_twist_stays_at_it():
    assert wind(0.3, 0.25, LIMIT) == (LIMIT, 0.0)
    assert wind(-0.3, -0.25, LIMIT) == (-LIMIT, 0.0)


def test_a_reversal_winds_through_twice_the_limit_before_the_tip_turns():
    w, turned = LIMIT, 0.0
    for _ in range(100):                       # the base turns back by 1 rad in steps
        w_new, _ = wind(w, -0.01, LIMIT)
        turned += -0.01 - (w_new - w)          # the tip turns by the base's turn less the twist's
        w = w_new
    assert np.isclose(w, -LIMIT) and np.isclose(turned, -(1.0 - 2 * LIMIT))
