"""When the drives count as following the commands, and the time lost summed over a goal."""
from needle_controller.driver_watch import DriverWatch, LossTimer
import pytest


def watching(enabled=True, reason=''):
    w = DriverWatch(status_timeout=0.5, joint_timeout=0.1)
    w.on_status(10.0, enabled, reason)
    w.on_joints(10.0)
    return w


def test_fresh_status_and_joints_follow():
    assert watching().problem(10.05) is None


def test_no_status_at_all_is_a_silent_driver():
    assert DriverWatch(0.5, 0.1).problem(0.0) == (False, 'no driver status received', 0.0)


def test_motion_disabled_is_final_with_its_reason():
    assert watching(False, 'insertion: FAULT').problem(10.0) == (
        True, 'driver: motion disabled (insertion: FAULT)', 10.0)


def test_a_silent_status_is_not_final():
    disabled, why, since = watching().problem(10.6)
    assert not disabled and 'silent for 0.600 s' in why and since == 10.0


def test_stale_joint_states_are_not_final():
    w = watching()
    w.on_status(10.2, True, '')
    disabled, why, since = w.problem(10.2)
    assert not disabled and 'joint states stale: 0.200 s old' in why and since == 10.0


def test_an_older_joint_stamp_does_not_make_the_joints_stale():
    w = watching()
    w.on_joints(9.0)
    assert w.problem(10.05) is None


def test_loss_timer_sums_spells_from_when_each_began():
    t = LossTimer()
    assert t.update(0.0) == 0.0
    t.update(1.0, since=0.9)               # noticed at 1.0, began at 0.9
    assert t.update(1.3, since=0.9) == pytest.approx(0.4)
    assert t.update(1.5) == pytest.approx(0.6)
    t.update(2.0, since=1.2)               # began before the previous spell ended: from its end
    assert t.update(2.25, since=1.2) == pytest.approx(1.35)
