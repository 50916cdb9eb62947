"""Inputs from joint feedback (adding up to the measured motion) or from commands."""
import math

from needle_estimator.joint_motion import JointMotion
import numpy as np
import pytest


def test_commands_without_feedback():
    m = JointMotion()
    m.start(0.0)
    m.set_command(0.005, 1.0)
    assert np.allclose(m.advance(0.5), (0.005, 1.0))
    assert m.advance(0.5) == (0.0, 0.0) and m.advance(0.4) == (0.0, 0.0)


def test_feedback_motion_adds_up_despite_extrapolation_errors():
    """Steps that end between joint states, with changing velocities, sum to the joint motion."""
    m = JointMotion(feedback_timeout=0.1)
    m.add_joint_state(0.0, 0.010, 0.3)
    m.start(0.0)
    m.set_command(1.0, 1.0)                      # ignored: the feedback is fresh
    rng = np.random.default_rng(1)
    joints, handed, last = np.array([0.010, 0.3]), np.zeros(2), 0.0
    for tick in np.arange(1, 51) * 0.01:
        velocity = rng.uniform(-1, 1, 2) * [0.005, 6.0]
        joints += velocity * 0.01
        m.add_joint_state(tick, *joints)                       # velocity by differencing
        for step in (tick + 0.003, tick + 0.006):              # past it: extrapolated
            handed += np.array(m.advance(step)) * (step - last)
            last = step
    assert np.allclose(handed + [0.010, 0.3], joints + velocity * 0.006, atol=1e-12)
    assert np.allclose(m.travelled, handed, atol=1e-12)


def test_reported_velocity_extrapolates():
    m = JointMotion()
    m.add_joint_state(0.0, 0.0, 0.0, 0.004, -2.0)
    m.start(0.0)
    assert np.allclose(m.advance(0.05), (0.004, -2.0))


def test_stale_feedback_falls_back_to_commands_then_the_joints_decide():
    """The commanded guess over a gap is replaced by what the joints really did."""
    m = JointMotion(feedback_timeout=0.1)
    m.add_joint_state(0.0, 0.0, 0.0, 0.0, 0.0)
    m.start(0.0)
    m.set_command(0.005, 0.5)
    assert np.allclose(m.advance(0.05), (0.0, 0.0))          # fresh feedback: standing still
    assert np.allclose(m.advance(0.5), (0.005, 0.5))         # stale: the command
    m.add_joint_state(0.6, 0.001, 0.3, 0.002, 0.1)           # back: the drives did less
    m.advance(0.7)
    assert np.allclose(m.travelled, [0.001 + 0.1 * 0.002, 0.3 + 0.1 * 0.1])


def test_commands_are_not_extrapolated_past_the_horizon():
    """
    A stall never turns into commanded motion beyond ``command_horizon``.

    The stall is of the feedback (or of this process); the horizon counts from the latest joint
    state.
    """
    m = JointMotion(feedback_timeout=0.1, command_horizon=0.1)
    m.add_joint_state(0.0, 0.02, 1.0, 0.0, 0.0)
    m.start(0.0)
    m.set_command(0.005, 2.0)
    m.advance(0.05)
    m.advance(9.75)                                          # one step over a 9.7 s gap
    assert np.allclose(m.travelled, [0.005 * 0.05, 2.0 * 0.05])


def test_commands_before_any_feedback_stop_at_the_horizon_from_the_start():
    m = JointMotion(command_horizon=0.2)
    m.start(1.0)
    m.set_command(0.005, 1.0)
    m.advance(1.1)
    m.advance(3.0)
    assert np.allclose(m.travelled, [0.001, 0.2])


def test_joint_position_is_measured_and_not_extrapolated_past_the_timeout():
    m = JointMotion(feedback_timeout=0.1)
    assert m.joint_position(0.0) is None
    m.add_joint_state(0.0, 0.050, 1.0, 0.005, 2.0)
    m.add_joint_state(0.01, 0.05005, 1.02, 0.005, 2.0)
    assert np.allclose(m.joint_position(0.005), [0.050025, 1.01])
    assert np.allclose(m.joint_position(5.0), [0.05005 + 0.0005, 1.02 + 0.2])


def test_joint_position_goes_on_with_the_drives_velocity_up_to_a_longer_horizon():
    """Joint states 0.3 s late: the drives still move, so the position must not stop at 0.1 s."""
    m = JointMotion(feedback_timeout=0.1)
    m.add_joint_state(0.0, 0.010, 1.0, 0.005, -2.0)
    assert np.allclose(m.joint_position(0.3, horizon=0.5), [0.010 + 0.0015, 1.0 - 0.6])
    assert np.allclose(m.joint_position(2.0, horizon=0.5), [0.010 + 0.0025, 1.0 - 1.0])
    assert np.allclose(m.joint_position(0.3), [0.010 + 0.0005, 1.0 - 0.2])


def test_out_of_order_joint_states_are_ignored():
    m = JointMotion()
    m.add_joint_state(1.0, 0.02, 0.0, 0.001, 0.0)
    m.add_joint_state(0.9, 0.50, 9.0)
    m.start(1.0)
    assert np.allclose(m.advance(1.05), (0.001, 0.0))


def test_first_feedback_after_start_joins_without_a_jump():
    m = JointMotion()
    m.start(0.0)
    m.add_joint_state(0.1, 0.05, 1.0, 0.005, 0.0)
    assert np.allclose(m.advance(0.15), (0.005, 0.0))


def test_steps_in_the_past_are_handed_out_again_from_the_kept_joint_states():
    m = JointMotion(feedback_timeout=0.1, history=0.5)
    m.start(0.0)
    for tick in range(31):
        m.add_joint_state(tick * 0.01, 0.0, 0.0)
    m.advance(0.3)                                 # on the feedback's scale, standing still
    saved = m.state()
    for tick in range(31, 81):                       # 0.8 s of joint states at 100 Hz
        t = tick * 0.01
        m.add_joint_state(t, 0.005 * (t - 0.3), 2.0 * (t - 0.3) ** 2)
    assert not m.covers(0.25) and m.covers(0.35)   # only the last 0.5 s are kept
    m.advance(0.8)
    m.restore(saved)
    m.advance(0.4)                                 # again from the saved state, to a kept state
    assert np.allclose(m.travelled, [0.0005, 0.02])
    m.advance(0.555)                               # between two kept states: interpolated
    assert np.allclose(m.travelled, [0.005 * 0.255, 2.0 * (0.25 ** 2 + 0.26 ** 2) / 2], atol=1e-12)


def test_a_non_finite_command_moves_nothing_as_the_driver_stops():
    m = JointMotion()
    m.start(0.0)
    m.set_command(0.005, 1.0)
    assert m.advance(0.1) == pytest.approx((0.005, 1.0))
    for bad in [(math.nan, 1.0), (0.005, math.inf)]:
        m.set_command(*bad)
        assert m.advance(m.state()[0][0] + 0.1) == (0.0, 0.0)
    assert m.travelled == pytest.approx([0.0005, 0.1])
