"""needle_base to the Aurora's readings: frame, mm, coil axis, a meaningless roll."""
import math

from needle_model.so3 import exp_so3, matrix_from_quat, vee
import numpy as np
import pytest
from sim_plant.aurora_frame import COIL_AXES, FieldGenerator, rpy_matrix
from sim_plant.aurora_tracker import AuroraTracker, TrackerModel


def rotation_of(reading):
    q0, qx, qy, qz = reading.quaternion
    return matrix_from_quat([qx, qy, qz, q0])


def test_rpy_is_yaw_then_pitch_then_roll_about_fixed_axes():
    roll, pitch, yaw = 0.3, -0.4, 1.1
    r = rpy_matrix((roll, pitch, yaw))
    rz = [[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]]
    ry = [[math.cos(pitch), 0, math.sin(pitch)], [0, 1, 0], [-math.sin(pitch), 0, math.cos(pitch)]]
    rx = [[1, 0, 0], [0, math.cos(roll), -math.sin(roll)], [0, math.sin(roll), math.cos(roll)]]
    assert np.allclose(r, np.array(rz) @ ry @ rx)


def test_defaults_put_the_generator_some_20_cm_away_and_turned():
    g = FieldGenerator()
    assert 0.15 < np.linalg.norm(g.position) < 0.25
    assert np.degrees(np.arccos((np.trace(g.rotation) - 1) / 2)) > 30


def test_a_point_on_an_aurora_axis_reads_on_that_axis_in_mm():
    g = FieldGenerator(position=(0.05, -0.2, 0.1), rpy=(0.5, 0.2, -1.0))
    for i in range(3):
        r = g.reading(g.position + 0.01 * g.rotation[:, i], [0, 0, 1], True, 0.25e-3)
        assert np.allclose(r.position, 10.0 * np.eye(3)[i], atol=1e-9)
        assert r.rms_error == pytest.approx(0.25)
    r_ab, p_ab = g.needle_base()                    # needle_base's origin, seen from aurora
    assert np.allclose(g.reading([0, 0, 0], [0, 0, 1], True, 0).position, 1e3 * p_ab)
    assert np.allclose(r_ab @ g.rotation, np.eye(3))


@pytest.mark.parametrize('axis', sorted(COIL_AXES))
def test_the_coil_axis_of_the_quaternion_is_the_tangent_and_the_roll_changes(axis):
    g = FieldGenerator(coil_axis=axis, seed=4)
    r_ab, _ = g.needle_base()
    tangent = np.array([0.3, -0.5, 0.81])
    tangent /= np.linalg.norm(tangent)
    rolls, first = [], None
    for _ in range(200):
        rot = rotation_of(g.reading([0.01, 0.0, 0.05], tangent, True, 0.0))
        assert np.allclose(rot @ COIL_AXES[axis], r_ab @ tangent, atol=1e-12)
        first = rot if first is None else first
        turn = first.T @ rot                                # a turn about the coil axis
        rolls.append(math.atan2(vee(turn) @ COIL_AXES[axis], (np.trace(turn) - 1) / 2))
    rolls = np.array(rolls)
    assert np.all(np.abs(np.diff(rolls)) > 1e-6)           # a new roll every reading
    assert np.std(rolls) > 1.4                              # spread over the whole turn


@pytest.mark.parametrize('tangent', [(0, 0, 1), (0, 0, -1)])
def test_a_tangent_along_or_against_the_coil_axis(tangent):
    g = FieldGenerator(rpy=(0.0, 0.0, 0.0))
    rot = rotation_of(g.reading([0, 0, 0], tangent, True, 0.0))
    assert np.allclose(rot @ [0, 0, 1], tangent, atol=1e-12)


def test_the_roll_is_seeded():
    def quaternions(seed):
        g = FieldGenerator(seed=seed)
        return [g.reading([0, 0, 0.05], [0, 0, 1], True, 0.0).quaternion for _ in range(5)]
    assert quaternions(2) == quaternions(2) and quaternions(2) != quaternions(3)


def test_an_invisible_coil_reads_missing():
    r = FieldGenerator().reading([np.nan] * 3, [np.nan] * 3, False, 0.0)
    assert not r.visible


def test_tracker_samples_keep_their_noise_and_land_in_aurora():
    model = TrackerModel(position_noise=0.5e-3, tangent_noise=0.01, dropout_probability=0.0,
                         outlier_probability=0.0, seed=5)
    tracker, g = AuroraTracker(model), FieldGenerator()
    r_ab, p_ab = g.needle_base()
    rot, p = exp_so3([0.2, -0.1, 0.4]), np.array([0.002, -0.001, 0.06])
    errors, angles = [], []
    for k in range(2000):
        assert tracker.due(k / model.rate)
        s = tracker.measure(rot, p)
        reading = g.sample_reading(s)
        assert np.allclose(reading.position, 1e3 * (r_ab @ s.position + p_ab))
        errors.append(np.array(reading.position) - 1e3 * (r_ab @ p + p_ab))
        axis = rotation_of(reading) @ [0, 0, 1]
        angles.append(math.acos(min(1.0, axis @ (r_ab @ rot[:, 2]))))
    assert np.sqrt(np.mean(np.square(errors))) == pytest.approx(0.5, rel=0.05)      # mm per axis
    assert np.sqrt(np.mean(np.square(angles)) / 2) == pytest.approx(0.01, rel=0.05)
