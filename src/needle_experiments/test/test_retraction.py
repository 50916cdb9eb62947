"""The retraction's stopping rule: back out at the speed, zero within one lead of the depth."""
import math

from needle_experiments.retraction import MAX_SPEED, Retraction, speed_problem
import pytest


def test_backs_out_at_the_speed_until_one_lead_above_the_depth():
    r = Retraction(target=0.030, speed=0.002, lead=0.02)       # stops 0.04 mm above 30 mm
    assert r.command(0.050) == -0.002
    assert r.command(0.03005) == -0.002 and not r.reached(0.03005)
    assert r.command(0.03003) == 0.0 and r.reached(0.03003)
    assert r.command(0.020) == 0.0                              # past it: never inserts


def test_the_lead_scales_with_the_speed():
    slow, fast = Retraction(0.0, 0.001, 0.02), Retraction(0.0, 0.004, 0.02)
    assert not slow.reached(0.00005) and fast.reached(0.00005)


def test_a_target_deeper_than_the_needle_is_refused():
    r = Retraction(target=0.040, speed=0.002)
    why = r.problem(0.030)
    assert 'deeper than the needle' in why and '40.0 mm' in why and '30.0 mm' in why
    assert r.problem(0.040) is None and r.problem(0.05) is None
    assert 'finite' in Retraction(math.nan, 0.002).problem(0.03)


def test_the_time_limit_allows_a_slower_retraction_than_commanded():
    r = Retraction(target=0.010, speed=0.002)
    assert r.time_limit(0.030) == pytest.approx(1.5 * 10.0 + 2.0)
    assert r.time_limit(0.005) == pytest.approx(2.0)


@pytest.mark.parametrize('speed', [0.0, -0.001, MAX_SPEED * 1.01, math.nan, math.inf])
def test_speeds_outside_the_bound_are_refused(speed):
    assert 'm/s: must be in (0, 0.005]' in speed_problem(speed)


def test_speeds_within_the_bound_pass():
    assert speed_problem(MAX_SPEED) is None and speed_problem(0.0005) is None
