"""Command shaping, clock-free: speed clamp, ramps, soft travel limits, watchdog."""
import math

import pytest
from robot_driver.command_shaper import AxisLimits, CommandShaper, stopping_speed

INSERTION = AxisLimits(max_velocity=0.02, max_acceleration=0.5, min_position=0.0,
                       max_position=0.15)
ROTATION = AxisLimits(max_velocity=4 * math.pi, max_acceleration=1000.0)
T = 0.01


def shaper(timeout=0.1):
    s = CommandShaper([INSERTION, ROTATION], timeout, feedback_age=2 * T, period=T)
    s.update(0.0, (0.0, 0.0), True)
    return s


def test_speed_is_clamped_and_reported():
    r = shaper().command((0.05, -20.0), 1.0, (0.0, 0.0), True)
    assert r.target == (0.02, -4 * math.pi)
    assert r.velocity_clamped == (True, True)
    assert r.acceleration_limited == (False, False)


def test_acceleration_is_limited_per_cycle_and_the_ramp_continues_without_commands():
    s = shaper()
    r = s.command((0.005, 2 * math.pi), 0.004, (0.0, 0.0), True)
    assert r.target == pytest.approx((0.5 * 0.004, 1000 * 0.004))
    assert r.acceleration_limited == (True, True)
    assert s.update(0.008, (0.0, 0.0), True).target == pytest.approx((0.004, 2 * math.pi))
    assert s.update(0.012, (0.0, 0.0), True).target == pytest.approx((0.005, 2 * math.pi))


def test_no_motion_unless_enabled():
    r = shaper().command((0.005, 1.0), 1.0, (0.0, 0.0), False)
    assert r.target == (0.0, 0.0) and not r.enabled


def test_watchdog_zeroes_the_request_after_the_timeout():
    s = shaper(timeout=0.1)
    s.command((0.005, 1.0), 1.0, (0.0, 0.0), True)
    assert s.watchdog_deadline == pytest.approx(1.1)
    assert not s.check_watchdog(1.099)
    assert s.check_watchdog(1.1)
    assert s.requested == [0.0, 0.0] and s.watchdog_deadline == math.inf
    assert not s.check_watchdog(2.0)            # tripped once
    assert s.update(1.2, (0.0, 0.0), True).target == (0.0, 0.0)


def test_stopping_speed_allows_exactly_one_reaction_time_and_a_braking_stop():
    v = stopping_speed(0.001, 0.5, 0.02)
    assert v * 0.02 + v * v / (2 * 0.5) == pytest.approx(0.001)
    assert stopping_speed(0.0, 0.5, 0.02) == stopping_speed(-1.0, 0.5, 0.02) == 0.0


@pytest.mark.parametrize('speed', [0.005, 0.02])
def test_carriage_stops_at_the_travel_limit_and_only_moves_away_from_it(speed):
    """Cycle by cycle, the position fed back one cycle late."""
    s = CommandShaper([INSERTION], 10.0, feedback_age=2 * T, period=T)
    position, feedback, v = 0.14, 0.14, 0.0
    for k in range(500):
        v = s.command((speed,), k * T, (feedback,), True).target[0]
        feedback, position = position, position + v * T
    assert v == pytest.approx(0.0, abs=1e-6)
    assert 0.15 - 0.00002 < position <= 0.15
    r = s.command((0.01,), 3.0, (position,), True)
    assert r.target == (0.0,) and r.soft_limited == (True,)
    assert s.command((-0.01,), 3.01, (position,), True).target[0] < 0


def test_a_drive_faster_than_its_target_is_braked_from_its_actual_speed():
    """
    Soft limit: the braking distance counts from the fed-back speed.

    That is when the fed-back speed exceeds the target.
    """
    s = CommandShaper([INSERTION], 10.0, feedback_age=2 * T, period=T)
    s.update(0.0, (0.0,), True)
    room = 0.02 * 2 * T + 50e-6       # 20 mm/s for the feedback's age leaves 50 um to brake in
    at_target = s.command((0.005,), T, (0.15 - room,), True, actual=(0.005,)).target[0]
    faster = s.command((0.005,), 2 * T, (0.15 - room,), True, actual=(0.02,)).target[0]
    assert at_target == pytest.approx(0.005) and faster < at_target
