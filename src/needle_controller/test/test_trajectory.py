"""Trajectory samples for law (22): validation and linear interpolation in time."""
from needle_controller.trajectory import Trajectory
import numpy as np
import pytest


def test_linear_interpolation_and_clamping():
    traj = Trajectory.from_samples([0.0, 1.0, 3.0],
                                   [[0, 0, 0], [0, 0, 0.01], [0, -0.01, 0.03]],
                                   [[0, 0, 0.01], [0, 0, 0.01], [0, -0.005, 0.01]])
    assert traj.end == 3.0
    p, v = traj.at(0.5)
    assert np.allclose(p, [0, 0, 0.005]) and np.allclose(v, [0, 0, 0.01])
    p, v = traj.at(2.0)
    assert np.allclose(p, [0, -0.005, 0.02]) and np.allclose(v, [0, -0.0025, 0.01])
    assert np.allclose(traj.at(-1.0)[0], [0, 0, 0]) and np.allclose(traj.at(10.0)[0],
                                                                    [0, -0.01, 0.03])


@pytest.mark.parametrize('t, p, words', [
    ([0.0], [[0, 0, 0]], 'at least 2'),
    ([0.0, 1.0], [[0, 0, 0], [0, np.nan, 0]], 'point 1 has a non-finite position'),
    ([0.0, 0.0], [[0, 0, 0], [0, 0, 0]], 'not strictly increasing'),
    ([-1.0, 1.0], [[0, 0, 0], [0, 0, 0]], '< 0'),
])
def test_bad_samples_are_named(t, p, words):
    with pytest.raises(ValueError, match=words):
        Trajectory.from_samples(t, p, np.zeros((len(t), 3)))
