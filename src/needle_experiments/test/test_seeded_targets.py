"""Seeded off-grid targets: in the volume, reachable with room, fixed by their seed."""
from needle_controller.laws import SlidingModeLaw
from needle_controller.reachability import check_target, clearance, torus_excess
from needle_experiments.seeded_targets import CLEARANCE, DEPTH, LATERAL, MAX_INSERTION, \
    seeded_targets
import numpy as np
import pytest

K = 1 / 0.128
LAW = SlidingModeLaw(0.005, 2 * np.pi, np.radians(10))


def test_targets_lie_in_the_volume_and_the_controller_accepts_each_with_room():
    targets = seeded_targets(40, 18, K, LAW)
    assert targets.shape == (40, 3)
    assert np.all((targets[:, 2] >= DEPTH[0]) & (targets[:, 2] <= DEPTH[1]))
    assert np.all(np.hypot(targets[:, 0], targets[:, 1]) <= LATERAL)
    assert np.all(clearance(torus_excess(targets, K), K) >= CLEARANCE)
    for e in targets:
        assert check_target(e, K, MAX_INSERTION, LAW).ok, e


def test_draws_the_torus_or_the_depth_limit_refuses_are_left_out():
    # a wide volume, most of it out of reach: none of the refused draws is kept
    targets = seeded_targets(20, 3, K, LAW, depth=(0.01, 0.2), lateral=0.25)
    assert np.all(clearance(torus_excess(targets, K), K) >= CLEARANCE)
    assert all(check_target(e, K, MAX_INSERTION, LAW).ok for e in targets)


def test_the_seed_fixes_the_targets():
    np.testing.assert_array_equal(seeded_targets(9, 18, K, LAW), seeded_targets(9, 18, K, LAW))
    assert not np.allclose(seeded_targets(9, 18, K, LAW), seeded_targets(9, 19, K, LAW))


def test_bad_volumes_are_refused_naming_the_values():
    with pytest.raises(ValueError, match='depth = \\(0.1, 0.05\\)'):
        seeded_targets(9, 1, K, LAW, depth=(0.1, 0.05))
    with pytest.raises(ValueError, match='mostly out of reach'):
        seeded_targets(3, 1, K, LAW, depth=(0.001, 0.002), lateral=0.001)
