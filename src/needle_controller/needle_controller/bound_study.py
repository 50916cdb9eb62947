"""
The Section VI simulation study of the error bound (14) (Fig. 2).

Random curvature k ~ U[1, 20] /m, initial errors ``e = [0, e_y, e_z]`` with
``e_y ~ U[-2/k, 0]``, ``e_z ~ U[0, 2/k]`` rejection-sampled to satisfy the
torus condition (6) (``sigma = 0``: the initial rotation done),
``lambda1 = 1 cm/s``, ``lambda_bar ~ U[1, 100]``; law (5) until ``e_z = 0``;
the final ``k ||e||`` is compared with ``beta_1(lambda_bar)``.
"""
from dataclasses import dataclass
import time

import numpy as np

from .error_bound import beta1
from .exact_sign_law import simulate_sign_law
from .reachability import torus_condition


@dataclass(frozen=True)
class StudyResult:
    """Per-run inputs and outcomes, and the summary figures."""

    k: np.ndarray           # [1/m]
    e0: np.ndarray          # initial errors [m]
    lambda_bar: np.ndarray
    error: np.ndarray       # final dimensionless error k ||e||
    bound: np.ndarray       # beta_1(lambda_bar); inf where the bound is not valid
    phases: np.ndarray
    runtime: float          # [s], simulation only

    @property
    def checked(self):
        """Return the runs with a valid bound (``lambda_bar > 1``)."""
        return np.isfinite(self.bound)

    @property
    def violations(self):
        return int(np.sum(self.error > self.bound))

    @property
    def max_ratio(self):
        return float(np.max(self.error[self.checked] / self.bound[self.checked]))


def sample_cases(n, rng):
    """``(k, e0, lambda_bar)`` for ``n`` runs, targets rejection-sampled for (6)."""
    k = rng.uniform(1.0, 20.0, n)
    e0 = np.zeros((n, 3))
    todo = np.arange(n)
    while todo.size:
        e0[todo, 1] = rng.uniform(-2.0, 0.0, todo.size) / k[todo]
        e0[todo, 2] = rng.uniform(0.0, 2.0, todo.size) / k[todo]
        todo = todo[~torus_condition(e0[todo], k[todo])]
    return k, e0, rng.uniform(1.0, 100.0, n)


def run_study(runs=1000, seed=1, step=1 / 16, lambda1=0.01):
    """Sample and simulate the study; deterministic for a given seed."""
    k, e0, lam = sample_cases(runs, np.random.default_rng(seed))
    start = time.perf_counter()
    e, _, phases = simulate_sign_law(e0, k, lambda1, lam * k * lambda1, step=step)
    runtime = time.perf_counter() - start
    return StudyResult(k, e0, lam, k * np.linalg.norm(e, axis=1), beta1(lam), phases, runtime)
