"""The inputs (u1, u2) of model (1) over a filter step, from the drives.

Joints: ``insertion`` [m] (u1 = its rate) and ``rotation`` [rad] (u2 = its
rate, positive about the tip's +z axis).  With fresh joint feedback the motion
handed to the filter over a step ends at the joint position at the step's end,
extrapolated from the latest joint state (with its reported velocity, or the
difference of the last two states) or, for a step in the past, interpolated
between the kept joint states.  The filter integrates the step with the
constant rate that covers it, so the motion it integrates adds up to the
measured joint motion: an extrapolation error shifts motion between steps but
does not accumulate.  Without fresh feedback (none yet, or older than
``feedback_timeout``) the step uses the commanded rates.  Feedback that
(re)appears is joined without a jump: the first step after it starts from the
feedback extrapolated back to the step's start.  ``travelled`` sums the
motion handed out since ``start``: insertion depth [m] and base rotation theta
[rad] (eq. 20) of the TipState message.

The joint states of the last ``history`` seconds are kept, so that steps in
the past can be handed out again from the measured motion (``state`` and
``restore`` save and put back what was handed out): the filter replays the
samples it fused on commands once late feedback covers them (tip_filter.py).
Between two kept joint states the position is interpolated linearly.
"""
import bisect
import collections

import numpy as np


class JointMotion:
    def __init__(self, feedback_timeout=0.1, history=1.0):
        self.feedback_timeout = feedback_timeout   # s
        self.history = history                     # s of joint states kept
        self._joint = None         # (stamp, position (2,), velocity (2,)): latest joint state
        self._stamps = collections.deque()         # the kept joint states, oldest first
        self._positions = collections.deque()
        self._command = np.zeros(2)
        self._handed = None        # (stamp, joint position (2,)) the filter has integrated up to
        self._on_feedback = False  # whether the handed position is on the feedback's scale
        self.travelled = np.zeros(2)

    def add_joint_state(self, stamp, insertion, rotation,
                        insertion_velocity=None, rotation_velocity=None):
        """A joint state [s, m, rad, m/s, rad/s]; velocities are differenced when not given."""
        if self._joint is not None and stamp <= self._joint[0]:
            return                                   # out of order or repeated: keep the latest
        position = np.array([insertion, rotation], dtype=float)
        if insertion_velocity is not None and rotation_velocity is not None:
            velocity = np.array([insertion_velocity, rotation_velocity], dtype=float)
        elif self._joint is not None:
            velocity = (position - self._joint[1]) / (stamp - self._joint[0])
        else:
            velocity = np.zeros(2)
        self._joint = (stamp, position, velocity)
        self._stamps.append(stamp)
        self._positions.append(position)
        while stamp - self._stamps[0] > self.history:
            self._stamps.popleft()
            self._positions.popleft()

    def set_command(self, u1, u2):
        """The commanded rates [m/s, rad/s], used while there is no fresh feedback."""
        self._command = np.array([u1, u2], dtype=float)

    def start(self, stamp):
        """Begin handing out motion at ``stamp`` (the filter's initial time)."""
        self._handed = (stamp, np.zeros(2))
        self._on_feedback = False
        self.travelled = np.zeros(2)

    def fresh(self, stamp):
        """Whether joint feedback newer than ``stamp - feedback_timeout`` has come."""
        return self._joint is not None and stamp - self._joint[0] <= self.feedback_timeout

    def stale(self, stamp):
        """Whether joint feedback has come, but none newer than ``stamp - feedback_timeout``."""
        return self._joint is not None and not self.fresh(stamp)

    def covers(self, stamp):
        """Whether the kept joint states reach back to ``stamp``."""
        return bool(self._stamps) and self._stamps[0] <= stamp

    def state(self):
        """What has been handed out (for ``restore``)."""
        return self._handed, self._on_feedback, self.travelled

    def restore(self, state):
        """Hand out again from a ``state`` saved earlier; the joint states received since are kept."""
        self._handed, self._on_feedback, self.travelled = state

    def advance(self, stamp):
        """Constant ``(u1, u2)`` covering ``[last stamp, stamp]``; hands that motion out."""
        t0, s0 = self._handed
        dt = stamp - t0
        if dt <= 0:
            return 0.0, 0.0
        fresh = self.fresh(stamp)
        if fresh:
            if not self._on_feedback:
                s0 = self._extrapolate(t0)
            target = self._position(stamp)
        else:
            target = s0 + self._command * dt
        self._handed = (stamp, target)
        self._on_feedback = fresh
        self.travelled = self.travelled + (target - s0)
        return tuple((target - s0) / dt)

    def _extrapolate(self, stamp):
        t, position, velocity = self._joint
        return position + velocity * (stamp - t)

    def _position(self, stamp):
        """Joint position at ``stamp``: past the latest state extrapolated, before it interpolated."""
        if stamp >= self._joint[0] or len(self._stamps) < 2:
            return self._extrapolate(stamp)
        i = min(max(bisect.bisect_right(self._stamps, stamp), 1), len(self._stamps) - 1)
        ta, tb = self._stamps[i - 1], self._stamps[i]
        w = (stamp - ta) / (tb - ta)
        return (1.0 - w) * self._positions[i - 1] + w * self._positions[i]
