"""
The simulated rig without ROS: the true needle, the tracker and the target coil.

:meth:`SimRig.step` takes the drives' shaft velocities over one runner step
(the same sub-steps of at most 1 ms for both drives), integrates the true tip
through model (1), and measures a tracker sample at every tracker frame time
that falls inside the step, on the pose at that sub-step. Samples wait in a
queue until their release time (the tracker's latency); the target coil,
when enabled, is sampled with the same frames and noise (Sec. IX-D).
"""
from collections import deque
from dataclasses import dataclass

from needle_model.needle_truth import NeedleDisturbances, TrueNeedle
import numpy as np

from .aurora_tracker import AuroraTracker, Sample, TrackerModel
from .tissue_motion import TargetMotion

STARTED_DEPTH = 1e-4   # m of carriage travel that marks the start of the insertion


@dataclass
class TargetCoil:
    """Target point carried by the tissue: initial position [m] and its motion."""

    position: np.ndarray
    motion: TargetMotion


class SimRig:
    """True needle + tracker (+ target coil); time in seconds on the caller's clock."""

    def __init__(self, curvature, tracker: TrackerModel, disturbances=NeedleDisturbances(),
                 target=None,
                 silence=(-1.0, 0.0)):
        """``silence``: (start, length) s after the insertion starts with no samples at all."""
        self.needle = TrueNeedle(curvature, disturbances)
        self.silence = silence
        self.tracker = AuroraTracker(tracker)
        self.target = target
        self.target_rng = np.random.default_rng(tracker.seed + 7919)
        self.queue = deque()
        self.insertion_start = None     # time the carriage started moving

    def step(self, t0, h, insertion_velocities, rotation_velocities):
        """Integrate sub-steps of ``h`` s from time ``t0``; queue the samples measured."""
        t = t0
        starts, carriage = self.needle.advance_substeps(h, insertion_velocities,
                                                        rotation_velocities)
        for (r, p), travel in zip(starts, carriage):
            if self.tracker.due(t):
                sample = self.tracker.measure(r, p)
                if not self.silent(t):
                    self.queue.append(sample)
            t += h
            if self.insertion_start is None and travel > STARTED_DEPTH:
                self.insertion_start = t

    def since_start(self, t):
        """Seconds since the insertion started (0 before it)."""
        return 0.0 if self.insertion_start is None else t - self.insertion_start

    def silent(self, t):
        """Return True inside the configured tracker silence."""
        start, length = self.silence
        return (start >= 0 and self.insertion_start is not None
                and start <= self.since_start(t) < start + length)

    def released(self, now):
        """Return the samples whose release time has come, oldest first."""
        out = []
        while self.queue and self.queue[0].release <= now:
            out.append(self.queue.popleft())
        return out

    def target_position(self, t):
        """Return the true target position [m] at time ``t`` (moves once the insertion started)."""
        if self.target is None:
            return None
        return self.target.position + self.target.motion.offset(self.since_start(t))

    def target_sample(self, sample: Sample):
        """
        Return the target coil seen in the same tracker frame as ``sample``.

        Same noise model.
        """
        true = self.target_position(sample.stamp)
        noise = self.tracker.model.position_noise
        return true + self.target_rng.normal(scale=noise, size=3)
