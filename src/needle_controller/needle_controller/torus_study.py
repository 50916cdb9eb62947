"""
The refusal near the torus (6): seeded targets just outside its surface.

Targets are uniform in volume within ``shell / k`` outside the torus surface,
in front of the tip (``e_z > 0``), at any azimuth, optionally only those whose
ideal insertion is within a depth limit. Every one satisfies (6) at
t = 0; :func:`check_target` with the law refuses those its alignment turn
carries inside (or past). All of them are run in the offline loop
(:func:`closed_loop.simulate`) to the ``e_z = 0`` crossing, so the final
errors of the targets (6) alone accepts and of those the turn check accepts
are both compared with the bound beta_1 / k (14). Defaults: law (19) with the
Sec. IX-B (Table I) gains, the phantom curvature k = 1/0.128 /m, 1 kHz.
"""
from dataclasses import dataclass
import time

import numpy as np

from .closed_loop import fixed_target, simulate
from .error_bound import error_bound
from .laws import SlidingModeLaw
from .reachability import check_target, clearance, ideal_insertion_length, torus_excess

TABLE_I_LAW = SlidingModeLaw(0.005, 2 * np.pi, np.radians(10))
K_PHANTOM = 1 / 0.128


def sample_near_torus(n, k, shell, rng, max_insertion=np.inf):
    """
    ``n`` errors [m] uniform in volume with ``0 < clearance <= shell / k`` and ``e_z > 0``.

    Only targets with ``ideal_insertion_length <= max_insertion`` [m].
    """
    r = 1.0 / k
    batches, count = [], 0
    while count < n:
        m = 50 * n
        lateral = (2 + shell) * r * np.sqrt(rng.uniform(size=m))    # density ~ lateral: volume
        forward = (1 + shell) * r * rng.uniform(size=m)
        azimuth = rng.uniform(-np.pi, np.pi, size=m)
        e = np.stack([lateral * np.cos(azimuth), lateral * np.sin(azimuth), forward], axis=-1)
        gap = clearance(torus_excess(e, k), k)
        e = e[(gap > 0) & (gap <= shell * r) & (forward > 0)]
        e = e[ideal_insertion_length(e, k) <= max_insertion]
        batches.append(e)
        count += len(e)
    return np.concatenate(batches)[:n]


@dataclass(frozen=True)
class TorusStudyResult:
    """Per-target checks and offline-loop outcomes."""

    e0: np.ndarray          # (n, 3) initial errors [m]
    refusal: np.ndarray     # (n,) Refusal value of check_target with the turn, '' if accepted
    message: list           # check_target messages
    error: np.ndarray       # (n,) final ||e|| of the offline loop [m]
    reason: np.ndarray      # (n,) Stop codes
    bound: float            # beta_1 / k [m]
    k: float                # [1/m]
    runtime: float          # [s], simulation only

    @property
    def accepted(self):
        return self.refusal == ''

    @property
    def above(self):
        """Targets whose final error exceeds beta_1 / k."""
        return self.error > self.bound

    @property
    def ratio(self):
        return self.error / self.bound

    @property
    def clearance(self):
        """Return the initial distance outside the torus surface [m]."""
        return clearance(torus_excess(self.e0, self.k), self.k)


def run_torus_study(targets=400, seed=1, shell=0.02, max_insertion=np.inf, law=TABLE_I_LAW,
                    k=K_PHANTOM, rate=1000.0):
    """Sample, check and simulate; deterministic for a given seed."""
    e0 = sample_near_torus(targets, k, shell, np.random.default_rng(seed), max_insertion)
    checks = [check_target(e, k, law=law) for e in e0]
    duration = 2 * float(ideal_insertion_length(e0, k).max()) / law.lambda1 + 5.0
    start = time.perf_counter()
    res = simulate(law, k, np.broadcast_to(np.eye(3), (targets, 3, 3)), np.zeros((targets, 3)),
                   fixed_target(e0), duration, rate=rate)
    runtime = time.perf_counter() - start
    return TorusStudyResult(e0, np.array([c.refusal.value if c.refusal else '' for c in checks]),
                            [c.message for c in checks], np.linalg.norm(res.e, axis=-1),
                            res.reason, float(error_bound(law.lambda1, law.lambda2, k)), k,
                            runtime)
