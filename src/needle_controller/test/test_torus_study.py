"""The refusal near the torus (6): no accepted target ends above beta_1 / k (offline loop)."""
from needle_controller.reachability import clearance, ideal_insertion_length, torus_excess
from needle_controller.torus_study import K_PHANTOM, run_torus_study, sample_near_torus
import numpy as np


def test_samples_lie_in_the_shell_in_front_of_the_tip():
    e = sample_near_torus(500, K_PHANTOM, 0.02, np.random.default_rng(4), max_insertion=0.15)
    gap = clearance(torus_excess(e, K_PHANTOM), K_PHANTOM)
    assert e.shape == (500, 3) and np.all(e[:, 2] > 0)
    assert np.all((gap > 0) & (gap <= 0.02 / K_PHANTOM))
    assert np.all(ideal_insertion_length(e, K_PHANTOM) <= 0.15)
    azimuth = np.arctan2(e[:, 1], e[:, 0])
    assert np.histogram(azimuth, bins=4, range=(-np.pi, np.pi))[0].min() > 80


def test_no_target_the_turn_check_accepts_ends_above_the_bound():
    """60 targets within 2 % of the surface that the node's depth limit (150 mm) allows."""
    res = run_torus_study(targets=60, seed=1, shell=0.02, max_insertion=0.15)
    accepted, above = res.accepted, res.above
    print(f'\n{int((~accepted).sum())} of 60 refused ({int((above & ~accepted).sum())} of them '
          f'end above beta_1/k, as {int(above.sum())} of all 60 do); worst accepted final/bound '
          f'{res.ratio[accepted].max():.3f}; simulation {res.runtime:.1f} s')
    assert not np.any(above & accepted)
    assert np.any(above)                    # (6) at t = 0 alone accepts targets that end above
    assert set(res.refusal[~accepted]) == {'lost_in_alignment_turn'}
