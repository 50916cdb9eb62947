"""Acceptance figures of the tip filter on seeded closed-loop simulations."""
from needle_estimator.estimator_study import (
    calibration_error, dropout_recovery, effects_study, monte_carlo, orientation_cases,
    outlier_rejection, position_accuracy, roll_convergence)
from needle_estimator.simulation import run_insertion, Scenario
from needle_estimator.tip_filter import SampleOutcome
import numpy as np

FIVE_DEG = np.radians(5.0)


def test_position_rms_below_0_6_of_the_tracker_noise():
    estimate, measurement = position_accuracy()
    assert np.isclose(measurement, np.sqrt(3) * 0.25e-3, rtol=0.1)   # per axis 0.25 mm
    assert estimate / measurement < 0.6


def test_unknown_roll_converges_within_20_mm():
    at_20_mm, worst_after = roll_convergence(depth=0.03)
    assert at_20_mm < FIVE_DEG and worst_after < FIVE_DEG


def test_average_nees_inside_the_95_percent_band():
    mc = monte_carlo(runs=50, depth=0.04)           # the first 40 mm: the roll transient
    assert mc.fraction_inside > 0.8
    assert mc.band[0] < np.median(mc.average_nees) < mc.band[1]


def test_outlier_rejected():
    outcome, rejected, worst_after = outlier_rejection()
    assert outcome is SampleOutcome.REJECTED
    assert rejected <= 2                       # the outlier, and at most one false alarm
    assert worst_after < 0.3e-3


def test_dropout_survived():
    settled, worst_during, growth = dropout_recovery()
    assert growth > 1.0 and worst_during < 1e-3
    assert settled < 0.3e-3


def test_curvature_calibration_within_2_percent():
    error, residual = calibration_error()
    assert abs(error) < 0.02
    assert np.isclose(residual, np.sqrt(2) * 0.25e-3, rtol=0.15)


def test_any_initial_orientation():
    """No singular orientation: every case converges, and alike (the filter is frame-invariant)."""
    cases = orientation_cases()
    rolls = np.array([roll for roll, _ in cases.values()])
    assert np.all(rolls < FIVE_DEG) and np.ptp(rolls) < np.radians(0.5)
    assert all(ratio < 0.6 for _, ratio in cases.values())


def test_commands_only_fallback_matches_feedback_with_ideal_drives():
    """Without joint states the filter integrates the commands; ideal drives follow them."""
    logs = [run_insertion(Scenario(roll_offset=np.pi / 2, depth=0.02, joint_feedback=feedback), 8)
            for feedback in (True, False)]
    assert np.allclose(logs[0].position, logs[1].position, atol=1e-12)
    assert np.allclose(logs[0].rotation, logs[1].rotation, atol=1e-12)


def test_windup_and_curvature_states_keep_the_pose_under_both_effects():
    """Windup 45 deg at 100 mm, k 20 % over the prior: roll p95 <= 10 deg, k within 3 %."""
    study = effects_study(runs=9)
    assert study.roll_p95 < np.radians(10.0)
    off_axis = np.any(study.targets[:, :2] != 0, axis=1)   # on axis the path bends too little
    assert np.all(study.curvature_after_40mm[off_axis] < 0.03)
    fraction, band, average = study.nees
    assert fraction > 0.8 and band[0] < np.median(average) < band[1]


def test_without_the_states_the_same_effects_break_the_filter():
    study = effects_study(runs=9, filter_windup=0.0, curvature_sigma=0.0)
    assert study.roll_p95 > np.radians(10.0)
    assert np.all(np.abs(study.curvature_at_40mm) > 0.1)
    fraction, band, average = study.nees
    assert np.median(average) > band[1]
