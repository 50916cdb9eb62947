"""Sigma (4) and the laws (5), (19), (21), (22): signs per Fig. 1, speed limits, hysteresis."""
from needle_controller.laws import RotationLimitedLaw, RotationState, SlidingModeLaw, TrackingLaw
from needle_controller.sliding_surface import sigma
from needle_model.unicycle import propagate_error
import numpy as np
import pytest

LAW5 = SlidingModeLaw(0.005, 2 * np.pi)
LAW19 = SlidingModeLaw(0.005, 2 * np.pi, np.radians(10))


@pytest.mark.parametrize('e, lo, hi', [
    ([0.01, -0.01, 0.05], 0, np.pi / 2),             # +x, -y: blue region, sigma > 0
    ([0.01, 0.01, 0.05], np.pi / 2, np.pi),          # +x, +y
    ([-0.01, -0.01, 0.05], -np.pi / 2, 0),           # -x, -y: red region, sigma < 0
    ([-0.01, 0.01, 0.05], -np.pi, -np.pi / 2),       # -x, +y
])
def test_sigma_sign_and_law_direction_per_quadrant(e, lo, hi):
    s = sigma(e)
    assert lo < s < hi
    for law in (LAW5, LAW19):
        u1, u2, _ = law.command(np.array(e), RotationState())
        assert u1 == 0.005 and np.sign(u2) == np.sign(s)
        # rotating the tip by u2 dt in the commanded direction reduces |sigma| by exactly |u2| dt
        dt = 1e-3
        rotated = propagate_error(np.array(e), 0.0, u2, 7.8, dt)
        assert np.isclose(abs(sigma(rotated)), abs(s) - abs(u2) * dt, atol=1e-12)


def test_manifold_is_the_minus_y_half_plane_and_insertion_there_turns_towards_the_target():
    e = np.array([0.0, -0.02, 0.08])
    assert sigma(e) == 0 and LAW5.command(e, RotationState()).u2 == 0
    assert abs(sigma([0.0, 0.02, 0.08])) == pytest.approx(np.pi)
    # the tip curves towards -y (model 1): the target's angle off the tip axis shrinks
    after = propagate_error(e, 0.005, 0.0, 1 / 0.128, 1.0)

    def angle(v):
        return np.arctan2(np.hypot(v[0], v[1]), v[2])

    straight = e - [0, 0, 0.005]
    assert angle(after) < angle(straight) - 0.02 and after[0] == pytest.approx(0.0, abs=1e-15)


def test_speed_limits_hold_by_construction():
    e = np.random.default_rng(1).normal(scale=0.05, size=(2000, 3))
    state = RotationState.zeros(2000)
    for law in (LAW5, LAW19, RotationLimitedLaw(LAW19, np.radians(270), np.radians(45))):
        theta = np.linspace(-10, 10, 2000)
        u1, u2, _ = law.command(e, RotationState(theta, state.limiting))
        assert np.all(u1 == 0.005) and np.all(np.abs(u2) <= 2 * np.pi)
    tracking = TrackingLaw(0.005, 2 * np.pi, k_p=0.5, u1_max=0.02, epsilon=np.radians(1))
    u1, u2, _ = tracking.command(e, state, desired_speed=0.01)
    assert np.all((0 <= u1) & (u1 <= 0.02)) and np.all(np.abs(u2) <= 2 * np.pi / 0.005 * 0.02)
    assert np.all(u1[e[:, 2] < -0.02] == 0.0)        # never retracts
    assert np.allclose(u1[np.abs(e[:, 2]) < 0.01], 0.01 + 0.5 * e[np.abs(e[:, 2]) < 0.01, 2])


def test_boundary_layer_is_linear_inside_and_saturated_outside():
    s = np.radians([-30, -10, -5, 0, 5, 10, 30])
    e = np.stack([np.sin(s), -np.cos(s), np.ones_like(s)], axis=-1) * 0.01
    u2 = LAW19.command(e, RotationState()).u2
    assert np.allclose(u2, 2 * np.pi * np.clip(s / np.radians(10), -1, 1))


def test_rotation_limit_hysteresis():
    law = RotationLimitedLaw(LAW19, np.radians(270), np.radians(45))
    e = np.array([0.01, 0.0, 0.05])                  # sigma = +90 deg: the free law turns +
    state = RotationState(np.radians(271.0), False)
    u2, state = law.command(e, state)[1:]
    assert state.limiting and u2 == -2 * np.pi        # above theta_max: unwind
    u2, state = law.command(e, RotationState(np.radians(100.0), state.limiting))[1:]
    assert state.limiting and u2 == -2 * np.pi        # still unwinding between alpha and theta_max
    u2, state = law.command(e, RotationState(np.radians(44.0), state.limiting))[1:]
    assert not state.limiting and u2 == 2 * np.pi     # below alpha: free again
    assert RotationState(1.0).integrated(-2.0, 0.25).theta == 0.5    # eq. (20)


@pytest.mark.parametrize('make', [
    lambda: SlidingModeLaw(0.0, 1.0), lambda: SlidingModeLaw(0.005, -1.0),
    lambda: SlidingModeLaw(0.005, 1.0, -0.1), lambda: RotationLimitedLaw(LAW19, 1.0, 2.0),
    lambda: TrackingLaw(0.005, 1.0, k_p=-1.0, u1_max=0.1),
    lambda: TrackingLaw(0.005, 1.0, 0.5, 0.0),
])
def test_invalid_parameters_are_refused(make):
    with pytest.raises(ValueError):
        make()
