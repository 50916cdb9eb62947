"""When the drives count as following the commands, and the time lost summed over a goal."""
import pytest

from needle_controller.driver_watch import DriverWatch, LossTimer


def watching(enabled=True, reason=''):
    w = DriverWatch(status_timeout=0.5, joint_timeout=0.1)
    w.on_status(10.0, enabled, reason)
    w.on_joints(10.0)
    return w


def test_fresh_status_and_joints_follow():
    assert watching().problem(10.05) is None


def test_no_status_at_all_is_a_silent_driver():
    assert DriverWatch(0.5, 0.1).problem(0.0) == (False, 'no driver status received')


def test_motion_disabled_is_final_with_its_reason():
    assert watching(False, 'insertion: FAULT').problem(10.0) == (
        True, 'driver: motion disabled (insertion: FAULT)')


def test_a_silent_status_is_not_final():
    disabled, why = watching().problem(10.6)
    assert not disabled and 'silent for 0.600 s' in why


def test_stale_joint_states_are_not_final():
    w = watching()
    w.on_status(10.2, True, '')
    disabled, why = w.problem(10.2)
    assert not disabled and 'joint states stale: 0.200 s old' in why


def test_an_older_joint_stamp_does_not_make_the_joints_stale():
    w = watching()
    w.on_joints(9.0)
    assert w.problem(10.05) is None


def test_loss_timer_sums_spells():
    t = LossTimer()
    assert t.update(0.0, False) == 0.0
    t.update(1.0, True)
    assert t.update(1.3, True) == pytest.approx(0.3)
    assert t.update(1.5, False) == pytest.approx(0.5)
    t.update(2.0, True)
    assert t.update(2.25, True) == pytest.approx(0.75)
