"""
A simulated 5-DOF electromagnetic tracker (NDI Aurora-like) on the needle tip.

Samples at ``rate`` Hz: position with isotropic Gaussian noise of standard
deviation ``position_noise`` per axis, tangent (tip z axis) tilted about the
tip x and y axes by Gaussian angles of standard deviation ``tangent_noise``
each; the coil's roll is not measured. Each sample carries
its frame number and the time it was measured, and is released ``latency``
seconds later. Occasional dropouts (coil not visible for ``dropout_duration``)
and outliers (an offset of ``outlier_magnitude`` in a random direction) occur
with the given probabilities per sample. Seeded: the same seed gives the same
noise.
"""
from dataclasses import dataclass
from typing import Optional

from needle_model.so3 import exp_so3
import numpy as np


@dataclass(frozen=True)
class TrackerModel:
    """Tracker settings (SI units)."""

    rate: float = 40.0
    position_noise: float = 0.25e-3     # m, per axis
    tangent_noise: float = np.radians(0.3)  # rad, per tilt axis
    latency: float = 0.0
    dropout_probability: float = 0.0
    dropout_duration: float = 0.5
    outlier_probability: float = 0.0
    outlier_magnitude: float = 10e-3
    seed: int = 1


@dataclass
class Sample:
    """One tracker sample: what the TrackerSample message carries."""

    stamp: float                 # s, measurement time
    position: np.ndarray         # m, needle_base
    tangent: np.ndarray          # unit vector, needle_base
    visible: bool
    frame_number: int
    rms_error: float             # m, the tracker's own fit figure
    release: float               # s, when the sample leaves the tracker


class AuroraTracker:
    """Produces samples of the true tip at the tracker's frame times."""

    def __init__(self, model: TrackerModel):
        self.model = model
        self.rng = np.random.default_rng(model.seed)
        self.frame = 0
        self.next_time: Optional[float] = None
        self.hidden_until = -np.inf

    def due(self, t) -> bool:
        """
        Return True when a tracker frame falls at or before time ``t``.

        Frames that a stall of the simulation let pass unmeasured are lost (the
        frame number skips them) and the schedule restarts at ``t``: a frame is
        never measured on a pose later than its stamp by more than a call period.
        """
        period = 1.0 / self.model.rate
        if self.next_time is None:
            self.next_time = t
        elif t - self.next_time >= period - 1e-9:
            self.frame += int((t - self.next_time + 1e-9) // period)
            self.next_time = t
        return t >= self.next_time - 1e-9

    def measure(self, rotation, position) -> Sample:
        """Return the sample of the frame due now, measured on the true pose (R, p)."""
        m, t = self.model, self.next_time
        self.next_time += 1.0 / m.rate
        self.frame += 1
        if m.dropout_probability > 0 and self.rng.random() < m.dropout_probability:
            self.hidden_until = t + m.dropout_duration
        pos = position + self.rng.normal(scale=m.position_noise, size=3)
        tilt = np.array([*self.rng.normal(scale=m.tangent_noise, size=2), 0.0])
        tangent = rotation @ exp_so3(tilt) @ np.array([0.0, 0.0, 1.0])
        if m.outlier_probability > 0 and self.rng.random() < m.outlier_probability:
            direction = self.rng.normal(size=3)
            pos = pos + m.outlier_magnitude * direction / np.linalg.norm(direction)
        visible = t >= self.hidden_until
        if not visible:
            pos, tangent = np.full(3, np.nan), np.full(3, np.nan)
        return Sample(stamp=t, position=pos, tangent=tangent, visible=visible,
                      frame_number=self.frame,
                      rms_error=m.position_noise, release=t + m.latency)
