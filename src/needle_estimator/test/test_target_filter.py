"""TargetFilter: the target coil's noisy samples averaged while the target moves."""
import math

from needle_estimator.target_filter import TargetFilter
from needle_estimator.tip_filter import SampleOutcome
import numpy as np
import pytest

SIGMA = 2.5e-4      # m per axis, the tracker's default noise
RATE = 40.0         # Hz
TARGET = np.array([0.01, -0.015, 0.09])
DISPLACEMENT = np.array([0.002, -0.0109, 0.002])   # Table III, trial 3


def moving(t, start=2.0, duration=8.0):
    """Return the sim plant's half-cosine deformation profile (tissue_motion.py)."""
    s = np.clip((t - start) / duration, 0.0, 1.0)
    return TARGET + DISPLACEMENT * 0.5 * (1.0 - np.cos(np.pi * s))


def run(truth, seed, seconds=20.0):
    """Return (times, true positions, filtered positions, raw samples) of one run at 40 Hz."""
    rng = np.random.default_rng(seed)
    f = TargetFilter(SIGMA)
    t = np.arange(0.0, seconds, 1.0 / RATE)
    x = np.array([truth(ti) for ti in t])
    z = x + rng.normal(scale=SIGMA, size=x.shape)
    est, rejected = [], 0
    for ti, zi in zip(t, z):
        rejected += f.update(ti, zi) is SampleOutcome.REJECTED
        est.append(f.position)
    assert rejected <= 0.01 * len(t)         # the 0.999 gate rejects about 0.1 % of good samples
    return t, x, np.array(est), z


def test_static_target_noise_is_averaged():
    final, raw = [], []
    for seed in range(20):
        _, x, est, z = run(lambda t: TARGET, seed, seconds=10.0)
        final.append(np.linalg.norm(est[-1] - x[-1]))
        raw.append(np.linalg.norm(z[-1] - x[-1]))
    rms, raw_rms = np.sqrt(np.mean(np.square(final))), np.sqrt(np.mean(np.square(raw)))
    print(f'static target after 10 s: filtered {rms * 1e3:.3f} mm RMS, raw sample '
          f'{raw_rms * 1e3:.3f} mm')
    assert rms < 0.1e-3 < 0.3e-3 < raw_rms


def test_moving_target_is_followed_and_settles():
    lag, final = [], []
    for seed in range(10):
        t, x, est, _ = run(moving, seed)
        err = np.linalg.norm(est - x, axis=1)
        lag.append(err[(t > 2.0) & (t < 10.0)].max())
        final.append(err[-1])
    print(f'moving target: largest error while moving {max(lag) * 1e3:.3f} mm, '
          f'final {np.sqrt(np.mean(np.square(final))) * 1e3:.3f} mm RMS')
    assert max(lag) < 0.6e-3            # 11.3 mm of motion followed within 0.6 mm
    assert np.sqrt(np.mean(np.square(final))) < 0.12e-3


def test_outlier_rejected_and_bad_samples_ignored():
    f = TargetFilter(SIGMA)
    for i in range(40):
        f.update(i / RATE, TARGET)
    before = f.position
    assert f.update(1.0, TARGET + [0.005, 0.0, 0.0]) is SampleOutcome.REJECTED
    assert np.allclose(f.position, before, atol=1e-6)
    assert f.update(1.025, [math.nan, 0.0, 0.0]) is SampleOutcome.SKIPPED
    assert f.update(0.5, TARGET) is SampleOutcome.DROPPED
    assert f.update(1.05, TARGET) is SampleOutcome.FUSED


@pytest.mark.parametrize('jump_after', [0.0, 2.0])   # a relocated coil; a gap beyond the timeout
def test_restarts_on_a_moved_coil_or_a_gap(jump_after):
    f = TargetFilter(SIGMA, max_consecutive_rejections=5, timeout=1.0)
    for i in range(40):
        f.update(i / RATE, TARGET)
    moved = TARGET + [0.0, 0.01, 0.0]
    t = 1.0 + jump_after
    outcomes = [f.update(t + i / RATE, moved) for i in range(7)]
    expected = [SampleOutcome.REJECTED] * 5 + [SampleOutcome.INITIALISED] if jump_after == 0.0 \
        else [SampleOutcome.INITIALISED]
    assert outcomes[:len(expected)] == expected
    assert f.restarts == 1
    assert np.allclose(f.position, moved, atol=1e-9)
