"""Registration to needle_base: the reference and roll conventions, round trips, refusals."""
import math

from needle_model.so3 import exp_so3
from needle_model.unicycle import propagate
from needle_tracker.registration import (
    bevel_offset, reference, register, Registration, RegistrationError, RestLimits, wrap)
import numpy as np
import pytest

K = 1 / 0.128


def unit(v):
    return np.asarray(v, dtype=float) / np.linalg.norm(v)


def rest_samples(rng, origin, tangent, n=40, position_noise=0.25e-3, tangent_noise=0.005):
    """Tip samples at rest with Aurora-like noise."""
    p = origin + rng.normal(scale=position_noise, size=(n, 3))
    t = np.array([unit(tangent + rng.normal(scale=tangent_noise, size=3)) for _ in range(n)])
    return p, t


def test_reference_is_normal_to_the_tangent_and_switches_to_y_near_x():
    rng = np.random.default_rng(1)
    for _ in range(200):
        t = unit(rng.normal(size=3))
        r = reference(t)
        assert abs(np.linalg.norm(r) - 1) < 1e-12 and abs(r @ t) < 1e-12
        e = np.eye(3)[1] if abs(t[0]) > 0.9 else np.eye(3)[0]
        assert r @ e > 0 and np.linalg.norm(np.cross(np.cross(t, e), np.cross(t, r))) < 1e-12
    assert np.allclose(reference([1.0, 0.0, 0.0]), [0.0, 1.0, 0.0])
    assert np.allclose(reference([0.0, 0.0, -1.0]), [1.0, 0.0, 0.0])


def test_known_rotation_along_aurora_z():
    # z = aurora z: the reference is aurora x; phi = phi0 + theta_r = 0 puts y on it, x = y x z
    p = np.tile([0.01, 0.02, -0.15], (10, 1))
    reg = register(p, np.tile([0.0, 0.0, 1.0], (10, 1)), rotation_joint=-0.3,
                   insertion_joint=0.004, bevel_offset=0.3)
    assert np.allclose(reg.rotation, [[0, 1, 0], [-1, 0, 0], [0, 0, 1]], atol=1e-12)
    assert np.allclose(reg.origin, [0.01, 0.02, -0.15])
    assert np.allclose(reg.point([0.02, 0.02, -0.15]), [0.0, 0.01, 0.0])   # aurora +x is base +y
    pos, tan = reg.sample([0.01, 0.03, -0.14], [0.0, 1.0, 0.0])
    assert np.allclose(pos, [-0.01, 0.0, 0.01]) and np.allclose(tan, [-1.0, 0.0, 0.0])
    assert (reg.insertion_joint, reg.rotation_joint, reg.bevel_offset) == (0.004, -0.3, 0.3)


def test_roll_convention_gives_back_a_pose_built_with_a_known_phi():
    rng = np.random.default_rng(2)
    for _ in range(50):
        z = unit(rng.normal(size=3))
        phi, theta = rng.uniform(-math.pi, math.pi, size=2)
        ref = reference(z)
        y = math.cos(phi) * ref + math.sin(phi) * np.cross(z, ref)
        origin = rng.uniform(-0.2, 0.2, size=3)
        p, t = rest_samples(rng, origin, z)
        phi0 = wrap(phi - theta)
        reg = register(p, t, rotation_joint=theta, insertion_joint=0.0, bevel_offset=phi0)
        assert np.linalg.norm(reg.rotation[:, 1] - y) < 0.01          # tangent noise only
        assert np.allclose(reg.rotation.T @ reg.rotation, np.eye(3), atol=1e-12)
        assert np.isclose(np.linalg.det(reg.rotation), 1.0)
        assert abs(wrap(bevel_offset(z, -y, theta) - phi0)) < 1e-9


def test_bevel_offset_from_a_model_1_insertion_registers_its_curving_plane():
    """
    Insert along model (1) without rotation from a pose of known roll.

    The bend measured from the path gives the bevel offset, and a registration
    with it has the path's initial frame.
    """
    rng = np.random.default_rng(3)
    for _ in range(20):
        r0 = exp_so3(rng.normal(size=3))
        theta = rng.uniform(-math.pi, math.pi)
        _, end = propagate(r0, np.zeros(3), 0.005, 0.0, K, 6.0)       # 30 mm, no rotation
        tangent = r0[:, 2]
        bend = unit(end - (end @ tangent) * tangent)
        phi0 = bevel_offset(tangent, bend, theta)
        reg = register(np.zeros((10, 3)), np.tile(tangent, (10, 1)), theta, 0.0, phi0)
        assert np.allclose(reg.rotation, r0, atol=1e-9)
        assert -math.pi < phi0 <= math.pi


def test_round_trips_of_samples_and_points():
    rng = np.random.default_rng(4)
    p, t = rest_samples(rng, np.array([0.05, -0.1, -0.2]), unit([0.2, 0.95, 0.1]))
    reg = register(p, t, 1.0, 0.01, -2.0)
    pos, tan = reg.sample(reg.origin, reg.rotation[:, 2])
    assert np.allclose(pos, 0.0) and np.allclose(tan, [0.0, 0.0, 1.0])
    for q in rng.uniform(-0.3, 0.3, size=(20, 3)):
        assert np.allclose(reg.rotation @ reg.point(q) + reg.origin, q, atol=1e-15)
        d = unit(rng.normal(size=3))
        base_p, base_t = reg.sample(q, d)
        assert np.allclose(reg.rotation @ base_t, d) and np.isclose(np.linalg.norm(base_t), 1)
        assert np.allclose(base_p, reg.point(q))


def test_spreads_are_the_rms_figures():
    rng = np.random.default_rng(5)
    p, t = rest_samples(rng, np.zeros(3), np.array([0.0, 0.0, 1.0]), n=4000,
                        position_noise=0.2e-3, tangent_noise=0.004)
    reg = register(p, t, 0.0, 0.0, 0.0)
    assert reg.samples == 4000
    assert np.isclose(reg.position_spread, 0.2e-3 * math.sqrt(3), rtol=0.03)
    assert np.isclose(reg.tangent_spread, 0.004 * math.sqrt(2), rtol=0.03)


@pytest.mark.parametrize('case, words', [
    ('few', 'at least 10'),
    ('moving', 'position spread'),
    ('turning', 'tangent spread'),
    ('nan', 'not finite'),
])
def test_refusals_name_the_value(case, words):
    rng = np.random.default_rng(6)
    p, t = rest_samples(rng, np.zeros(3), np.array([0.0, 0.0, 1.0]), n=30)
    if case == 'few':
        p, t = p[:9], t[:9]
    elif case == 'moving':
        p = p + np.linspace(0.0, 0.01, 30)[:, None] * [0.0, 0.0, 1.0]
    elif case == 'turning':
        t = np.array([[math.sin(a), 0.0, math.cos(a)] for a in np.linspace(0.0, 0.2, 30)])
    else:
        p[3, 1] = np.nan
    with pytest.raises(RegistrationError, match=words):
        register(p, t, 0.0, 0.0, 0.0, RestLimits(min_samples=10))
    assert isinstance(register(*rest_samples(rng, np.zeros(3), np.array([0, 0, 1.0])),
                               0.0, 0.0, 0.0), Registration)


def test_wrap_is_half_open():
    assert wrap(math.pi) == math.pi and wrap(-math.pi) == math.pi
    assert math.isclose(wrap(3 * math.pi / 2), -math.pi / 2)
    assert math.isclose(wrap(-7.0), -7.0 + 2 * math.pi)
