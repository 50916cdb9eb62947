"""
Seeded targets off the paper's grid, reachable with room to spare.

Table I's nine targets lie on one 20 mm grid at 85 mm depth. These are drawn
by seed over a wider volume in front of the tip: depth (``e_z``) uniform in
``depth``, the lateral offset uniform over the disc of radius ``lateral``
(any azimuth). A draw is kept only when the controller would accept it
(:func:`needle_controller.reachability.check_target` with the goal's law,
its alignment turn included, within ``max_insertion``) and it lies at least
``min_clearance`` outside the torus (6): targets at its surface are the torus
study's, not these.
"""
from needle_controller.laws import SlidingModeLaw
from needle_controller.reachability import check_target, clearance, torus_excess
import numpy as np

DEPTH = (0.06, 0.12)        # m
LATERAL = 0.04              # m
MAX_INSERTION = 0.13        # m: room below the controller's 0.15 m depth limit
CLEARANCE = 0.005           # m outside the torus surface


def seeded_targets(n, seed, k, law: SlidingModeLaw, depth=DEPTH, lateral=LATERAL,
                   max_insertion=MAX_INSERTION, min_clearance=CLEARANCE):
    """Return ``n`` target errors [m] (rows) drawn by ``seed`` as the module says, for ``k``."""
    if not (0 < depth[0] < depth[1] and lateral > 0 and n >= 1):
        raise ValueError(f'need n >= 1, 0 < depth[0] < depth[1], lateral > 0; got n = {n}, '
                         f'depth = {depth}, lateral = {lateral}')
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(1000 * n):
        radius = lateral * np.sqrt(rng.uniform())
        azimuth = rng.uniform(-np.pi, np.pi)
        e = np.array([radius * np.cos(azimuth), radius * np.sin(azimuth),
                      rng.uniform(*depth)])
        if (clearance(torus_excess(e, k), k) >= min_clearance
                and check_target(e, k, max_insertion, law).ok):
            out.append(e)
            if len(out) == n:
                return np.array(out)
    raise ValueError(f'fewer than {n} reachable targets in {1000 * n} draws: the volume '
                     f'(depth {depth} m, lateral {lateral} m) is mostly out of reach for k = {k}')
