"""The following monitor, clock-free: ramps and feedback delay pass, a lasting deviation trips."""
from robot_driver.following import FollowingMonitor

T = 0.01                                # cycle [s]


def monitor():
    m = FollowingMonitor(tolerance=0.002, time_limit=0.1, acceleration=0.5, delay=2 * T)
    m.reset(0.0, 0.0)
    return m


def test_a_drive_that_ramps_two_cycles_late_is_never_judged_out():
    m = monitor()
    targets = [min(0.02, 0.5 * k * T) for k in range(100)]
    for k, target in enumerate(targets):
        actual = targets[k - 2] if k >= 2 else 0.0
        assert m.update(k * T, target, actual) is None, k


def test_a_velocity_out_of_tolerance_trips_after_the_time_limit_only():
    m = monitor()
    for k in range(10):
        assert m.update(k * T, 0.0, 0.0) is None
    for k in range(10, 20):                 # 5 mm/s while the target is zero: 0.09 s
        assert m.update(k * T, 0.0, 0.005) is None
    reason = m.update(0.2, 0.0, 0.005)
    assert reason is not None and 'following error' in reason


def test_no_fresh_feedback_is_not_judged():
    m = monitor()
    for k in range(50):
        assert m.update(k * T, 0.0, None) is None


def test_a_deviation_that_ends_in_time_resets_the_clock():
    m = monitor()
    for k in range(30):
        actual = 0.005 if k % 9 else 0.0    # back in the band every 9th cycle
        assert m.update(k * T, 0.0, actual) is None
