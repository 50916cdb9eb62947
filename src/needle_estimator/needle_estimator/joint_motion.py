"""The inputs (u1, u2) of model (1) over a filter step, from the drives.

Joints: ``insertion`` [m] (u1 = its rate) and ``rotation`` [rad] (u2 = its
rate, positive about the tip's +z axis).  With fresh joint feedback the motion
handed to the filter over a step ends at the joint position extrapolated from
the latest joint state to the step's end (with its reported velocity, or the
difference of the last two states).  The filter integrates the step with the
constant rate that covers it, so the motion it integrates adds up to the
measured joint motion: an extrapolation error shifts motion between steps but
does not accumulate.  Without fresh feedback (none yet, or older than
``feedback_timeout``) the step uses the commanded rates.  Feedback that
(re)appears is joined without a jump: the first step after it starts from the
feedback extrapolated back to the step's start.  ``travelled`` sums the
motion handed out since ``start``: insertion depth [m] and base rotation theta
[rad] (eq. 20) of the TipState message.
"""
import numpy as np


class JointMotion:
    def __init__(self, feedback_timeout=0.1):
        self.feedback_timeout = feedback_timeout   # s
        self._joint = None         # (stamp, position (2,), velocity (2,)): latest joint state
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

    def set_command(self, u1, u2):
        """The commanded rates [m/s, rad/s], used while there is no fresh feedback."""
        self._command = np.array([u1, u2], dtype=float)

    def start(self, stamp):
        """Begin handing out motion at ``stamp`` (the filter's initial time)."""
        self._handed = (stamp, np.zeros(2))
        self._on_feedback = False
        self.travelled = np.zeros(2)

    def advance(self, stamp):
        """Constant ``(u1, u2)`` covering ``[last stamp, stamp]``; hands that motion out."""
        t0, s0 = self._handed
        dt = stamp - t0
        if dt <= 0:
            return 0.0, 0.0
        fresh = self._joint is not None and stamp - self._joint[0] <= self.feedback_timeout
        if fresh:
            if not self._on_feedback:
                s0 = self._extrapolate(t0)
            target = self._extrapolate(stamp)
        else:
            target = s0 + self._command * dt
        self._handed = (stamp, target)
        self._on_feedback = fresh
        self.travelled = self.travelled + (target - s0)
        return tuple((target - s0) / dt)

    def _extrapolate(self, stamp):
        t, position, velocity = self._joint
        return position + velocity * (stamp - t)
