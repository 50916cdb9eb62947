"""The true needle: model (1) from shaft motion, and its disturbances."""
from needle_model.needle_truth import NeedleDisturbances, TrueNeedle
from needle_model.unicycle import propagate
import numpy as np
import pytest

K = 1 / 0.128


def test_matches_model_for_constant_inputs():
    n = TrueNeedle(K)
    n.advance(2.0, 0.005, 1.0)
    r, p = propagate(np.eye(3), np.zeros(3), 0.005, 1.0, K, 2.0)
    assert np.allclose(n.position, p, atol=1e-12) and np.allclose(n.rotation, r, atol=1e-12)
    assert np.isclose(n.depth, 0.01) and np.isclose(n.base_angle, 2.0)


def test_substeps_at_most_1ms_and_step_independent():
    a, b = TrueNeedle(K), TrueNeedle(K)
    a.advance(0.05, 0.005, 3.0)
    for _ in range(50):
        b.advance(0.001, 0.005, 3.0)
    assert np.allclose(a.position, b.position, atol=1e-15)


def test_substeps_of_varying_velocity_compose_exactly_and_report_their_start_frames():
    n = TrueNeedle(K)
    v_ins, v_rot = [0.001, 0.004, 0.005, 0.0], [0.0, 2.0, -6.0, 1.0]
    starts, carriage = n.advance_substeps(0.001, v_ins, v_rot)
    r, p = np.eye(3), np.zeros(3)
    for (r0, p0), u1, u2 in zip(starts, v_ins, v_rot):
        assert np.allclose(r0, r, rtol=0, atol=1e-15) and np.allclose(p0, p, rtol=0, atol=1e-15)
        r, p = propagate(r, p, u1, u2, K, 0.001)
    assert np.allclose(n.rotation, r, atol=1e-15) and np.allclose(n.position, p, atol=1e-15)
    assert np.allclose(carriage, np.cumsum(v_ins) * 0.001, atol=1e-18)


def test_torsional_lag_delays_tip_rotation():
    n = TrueNeedle(K, NeedleDisturbances(torsion_tau=0.2))
    n.advance(0.2, 0.0, np.pi)            # base turns pi/5
    lag = n.base_angle - n.tip_angle
    # first-order lag of a ramp: lag = w tau (1 - exp(-t/tau)) = pi * 0.2 * (1 - e^-1)
    assert np.isclose(lag, np.pi * 0.2 * (1 - np.exp(-1)), rtol=1e-2)   # 1 ms sub-steps


def test_curvature_grows_with_depth():
    flat, graded = TrueNeedle(K), TrueNeedle(K, NeedleDisturbances(curvature_slope=5.0))
    for n in (flat, graded):
        n.advance(10.0, 0.005, 0.0)
    assert graded.position[1] < flat.position[1] < 0      # bends harder towards -y
    assert np.isclose(graded.curvature(), K * (1 + 5.0 * 0.05))


def test_buckling_stalls_the_tip():
    n = TrueNeedle(K, NeedleDisturbances(buckle_start=0.01, buckle_length=0.005))
    n.advance(6.0, 0.005, 0.0)          # 30 mm of carriage travel
    assert np.isclose(n.carriage, 0.03) and np.isclose(n.depth, 0.025)


def test_windup_holds_the_tip_until_the_twist_reaches_its_depth_limit():
    """Without stick-slip the tip follows the base at the twist that the friction holds."""
    n = TrueNeedle(K, NeedleDisturbances(windup_at_100mm=np.radians(45.0)))
    twist = []
    for _ in range(200):                # 20 s at 5 mm/s, the base turning at 1 rad/s
        n.advance(0.1, 0.005, 1.0)
        twist.append(n.base_angle - n.tip_angle)
    assert np.isclose(n.depth, 0.1)
    limit = np.radians(45.0) * np.arange(1, 201) * 0.0005 / 0.1
    assert np.all(twist <= limit + 1e-12)
    assert np.isclose(twist[-1], np.radians(45.0), rtol=1e-4)   # 45 deg at 100 mm


def test_windup_with_stick_slip_jumps_the_tip_back_to_part_of_the_limit():
    n = TrueNeedle(K, NeedleDisturbances(windup_at_100mm=np.radians(45.0), windup_slip_ratio=0.5))
    n.advance(20.0, 0.005, 0.0)         # 100 mm in, no turn
    angles, twist = [], []
    for _ in range(1000):               # 4 s of the base turning at 1 rad/s, depth held
        n.advance(0.004, 0.0, 1.0)
        angles.append(n.tip_angle)
        twist.append(n.base_angle - n.tip_angle)
    limit = np.radians(45.0)
    slips = np.flatnonzero(np.diff(angles) > 0)
    assert 8 <= len(slips) <= 12        # 4 rad through slips of limit / 2 each: 10
    assert np.all(np.diff(angles)[np.diff(angles) > 0] > 0.49 * limit)     # jumps, not creep
    assert np.max(twist) <= limit + 1e-12 and np.min(twist[250:]) >= 0.5 * limit - 1e-3


def test_seeded_curvature_profile_varies_by_its_rms_around_the_configured_curvature():
    dist = NeedleDisturbances(curvature_variation=0.2, curvature_wavelength=0.03,
                              curvature_seed=3)
    a, b = TrueNeedle(K, dist), TrueNeedle(K, dist)
    other = TrueNeedle(K, NeedleDisturbances(curvature_variation=0.2, curvature_seed=4))
    depths = np.linspace(0.0, 3.0, 3001)        # 100 wavelengths
    s = np.array([a.profile(d) for d in depths])
    assert abs(np.mean(s)) < 0.05 and abs(np.sqrt(np.mean(s ** 2)) - 1.0) < 0.05
    assert np.array_equal(s[:100], [b.profile(d) for d in depths[:100]])   # by seed
    assert not np.allclose(s[:100], [other.profile(d) for d in depths[:100]])
    a.advance(2.0, 0.005, 0.0)
    assert np.isclose(a.curvature(), K * (1 + 0.2 * a.profile(0.01)))
    assert np.isclose(TrueNeedle(K).curvature(), K)             # off by default


def test_disturbances_out_of_range_are_refused_naming_the_value():
    for bad, name in ((NeedleDisturbances(windup_slip_ratio=0.0), 'windup_slip_ratio 0.0'),
                      (NeedleDisturbances(windup_at_100mm=-1.0), 'windup_at_100mm -1.0'),
                      (NeedleDisturbances(curvature_wavelength=0.0), 'curvature_wavelength 0.0')):
        with pytest.raises(ValueError, match=name):
            TrueNeedle(K, bad)
