"""
A consistent set of tracker samples to re-initialise the tip filter from.

After too many samples in a row fail the innovation gate, either the state or
the samples are wrong.  The filter then re-initialises only from a run of
samples that agree with each other and with the joint motion between them,
and that spans enough time that a burst of bogus samples (a reflection, a
glitch of the link) cannot make one by itself.

Two consecutive samples ``a``, ``b`` agree when the position moved along
``a``'s tangent by the insertion between them (model (1): ``dp/ds = R e3``),
within the curvature's sagitta ``k ds^2 / 2`` and a multiple of the tracker
noise, and the tangent turned by no more than ``k |ds|`` plus noise.
"""
import math

import numpy as np


class Reacquisition:
    """Collects consecutive agreeing samples; :meth:`add` says when a set is complete."""

    def __init__(self, curvature, position_sigma, tangent_sigma, count=8, span=0.15, sigmas=6.0):
        self.curvature = curvature              # 1/m
        self.position_tolerance = sigmas * math.sqrt(2.0) * position_sigma   # m
        self.tangent_tolerance = sigmas * math.sqrt(2.0) * tangent_sigma     # rad
        self.count = count                      # samples in a set
        self.span = span                        # s from the first to the last sample of a set
        self.restarts = 0                       # runs broken by a disagreeing sample
        self._run = []                          # (sample, insertion [m] at its stamp)

    def clear(self):
        self._run = []

    def add(self, sample, insertion):
        """
        Add a usable ``sample`` with the insertion joint [m] at its stamp.

        True once the run holds ``count`` agreeing samples spanning at least ``span``.
        """
        if self._run and not self.agree(*self._run[-1], sample, insertion):
            self._run = []
            self.restarts += 1
        self._run.append((sample, insertion))
        first = self._run[0][0]
        return len(self._run) >= self.count and sample.stamp - first.stamp >= self.span

    def agree(self, a, insertion_a, b, insertion_b):
        """Whether sample ``b`` follows from sample ``a`` by the insertion between them."""
        ds = insertion_b - insertion_a
        ta = np.asarray(a.tangent, dtype=float) / np.linalg.norm(a.tangent)
        tb = np.asarray(b.tangent, dtype=float) / np.linalg.norm(b.tangent)
        moved = np.asarray(b.position, dtype=float) - np.asarray(a.position, dtype=float) - ta * ds
        turned = math.acos(min(1.0, max(-1.0, float(ta @ tb))))
        return (float(np.linalg.norm(moved))
                <= self.position_tolerance + 0.5 * self.curvature * ds * ds
                and turned <= self.tangent_tolerance + self.curvature * abs(ds))
