"""The simulated tracker: noise statistics, frames, latency, dropouts, outliers, seeding."""
from needle_model.so3 import exp_so3
import numpy as np
from sim_plant.aurora_tracker import AuroraTracker, TrackerModel


def run(model, n=4000, r=np.eye(3), p=np.zeros(3)):
    tr = AuroraTracker(model)
    out, t = [], 0.0
    while len(out) < n:
        if tr.due(t):
            out.append(tr.measure(r, p))
        t += 0.001
    return out


def test_noise_rms_and_rate():
    r = exp_so3([0.3, -0.2, 1.0])
    s = run(TrackerModel(), r=r, p=np.array([0.01, 0.02, 0.03]))
    err = np.array([x.position for x in s]) - [0.01, 0.02, 0.03]
    assert np.isclose(np.sqrt((err ** 2).mean()), 0.25e-3, rtol=0.05)      # per axis
    ang = np.arccos(np.clip([x.tangent @ r[:, 2] for x in s], -1, 1))
    assert np.isclose(np.sqrt((ang ** 2).mean() / 2), np.radians(0.3), rtol=0.05)  # per tilt axis
    stamps = np.array([x.stamp for x in s])
    assert np.allclose(np.diff(stamps), 1 / 40, atol=1.5e-3)
    assert [x.frame_number for x in s[:3]] == [1, 2, 3]


def test_frames_missed_in_a_stall_are_lost_not_measured_late():
    tr = AuroraTracker(TrackerModel(dropout_probability=0.0, outlier_probability=0.0))
    assert tr.due(0.0) and tr.measure(np.eye(3), np.zeros(3)).frame_number == 1
    assert not tr.due(0.02)
    # a 0.5 s stall: 19 frames were due meanwhile
    assert tr.due(0.5)
    s = tr.measure(np.eye(3), np.zeros(3))
    assert s.stamp == 0.5 and s.frame_number == 21       # stamped when measured; frames 2-20 lost
    assert not tr.due(0.52) and tr.due(0.525)            # the 40 Hz schedule goes on from there


def test_same_seed_same_noise_other_seed_other_noise():
    a, b = run(TrackerModel(seed=7), 50), run(TrackerModel(seed=7), 50)
    c = run(TrackerModel(seed=8), 50)
    assert all(np.array_equal(x.position, y.position) for x, y in zip(a, b))
    assert not np.allclose(a[10].position, c[10].position)


def test_latency_dropouts_and_outliers():
    s = run(TrackerModel(latency=0.008, dropout_probability=0.01, outlier_probability=0.01,
                         seed=3))
    assert all(np.isclose(x.release - x.stamp, 0.008) for x in s)
    hidden = [x for x in s if not x.visible]
    assert hidden and all(np.isnan(x.position).all() for x in hidden)
    big = [x for x in s if x.visible and np.linalg.norm(x.position) > 5e-3]
    assert 0.3 * 40 < len(big) < 3 * 40      # ~1 % of 4000, each ~10 mm off
