"""Which consecutive samples agree with each other and with the insertion between them."""
from needle_estimator.measurement import TrackerSample
from needle_estimator.reacquisition import Reacquisition
import numpy as np

K = 1 / 0.128
Z = np.array([0.0, 0.0, 1.0])


def sample(stamp, position, tangent=Z):
    return TrackerSample(stamp, np.asarray(position, dtype=float),
                         np.asarray(tangent, dtype=float))


def test_motion_along_the_tangent_by_the_insertion_agrees():
    r = Reacquisition(K, 2.5e-4, 5e-3)
    assert r.agree(sample(0.0, [0, 0, 0.01]), 0.01, sample(0.1, [0, 0, 0.0105]), 0.0105)


def test_motion_the_joints_do_not_explain_disagrees():
    r = Reacquisition(K, 2.5e-4, 5e-3)
    assert not r.agree(sample(0.0, [0, 0, 0.01]), 0.01, sample(0.1, [0, 0, 0.015]), 0.0105)


def test_a_turn_beyond_the_curvature_disagrees():
    r = Reacquisition(K, 2.5e-4, 5e-3)
    tilted = [np.sin(0.1), 0.0, np.cos(0.1)]
    assert not r.agree(sample(0.0, [0, 0, 0]), 0.0, sample(0.1, [0, 0, 0.001], tilted), 0.001)


def test_a_disagreeing_sample_restarts_the_run():
    r = Reacquisition(K, 2.5e-4, 5e-3, count=3, span=0.05)
    assert not r.add(sample(0.0, [0, 0, 0]), 0.0)
    assert not r.add(sample(0.025, [0, 0, 0]), 0.0)
    assert not r.add(sample(0.05, [0.01, 0, 0]), 0.0)           # breaks the run
    assert r.restarts == 1
    assert not r.add(sample(0.075, [0.01, 0, 0]), 0.0)
    assert r.add(sample(0.1, [0.01, 0, 0]), 0.0)
