"""SI <-> counts for the lead screw carriage and the rotating collet."""
import math

import pytest
from robot_driver.scaling import AxisScaling


def test_lead_screw_one_pitch_is_one_screw_revolution():
    s = AxisScaling.lead_screw(pitch=0.002, counts_per_rev=4096, gear_ratio=3.0)
    assert s.to_counts(0.002) == 3 * 4096
    assert s.to_counts(0.005) == 30720          # 5 mm/s -> counts/s
    assert s.to_si(30720) == pytest.approx(0.005)


def test_rotary_one_turn_is_gear_ratio_motor_revolutions():
    s = AxisScaling.rotary(counts_per_rev=4096, gear_ratio=2.0)
    assert s.to_counts(2 * math.pi) == 8192
    assert s.to_si(-8192) == pytest.approx(-2 * math.pi)
