"""
The inputs (u1, u2) of model (1) over a filter step, from the drives.

Joints: ``insertion`` [m] (u1 = its rate) and ``rotation`` [rad] (u2 = its
rate, positive about the tip's +z axis).  With fresh joint feedback the motion
handed to the filter over a step ends at the joint position at the step's end,
extrapolated from the latest joint state (with its reported velocity, or the
difference of the last two states) or, for a step in the past, interpolated
between the kept joint states.  The filter integrates the step with the
constant rate that covers it, so the motion it integrates adds up to the
measured joint motion: an extrapolation error shifts motion between steps but
does not accumulate.

Without fresh feedback (none yet, or older than ``feedback_timeout``) the step
uses the commanded rates, but never further than ``command_horizon`` past the
latest joint state (or the start, before any): a stalled driver, bus or
process says nothing about the motion after that, and the drives stop by
themselves soon after their commands stop (the driver's watchdog, the drives'
consumer heartbeat).  The commanded guess stays on the feedback's scale, so
the first fresh step after a gap hands out what the joints really did: joint
positions decide, however long the gap.  Feedback that appears for the first
time is joined without a jump: that step starts from the joint position at the
step's start.  ``travelled`` sums the motion handed out since ``start``.

The joint states of the last ``history`` seconds are kept, so that steps in
the past can be handed out again from the measured motion (``state`` and
``restore`` save and put back what was handed out): the filter replays the
samples it fused on commands once late feedback covers them (tip_filter.py).
Between two kept joint states at most ``feedback_timeout`` apart the position
is interpolated linearly; across a longer gap (and before the oldest) it is
extrapolated back from the state after it with that state's velocity.
"""
import bisect
import collections
import math

import numpy as np


class JointMotion:
    def __init__(self, feedback_timeout=0.1, history=1.0, command_horizon=math.inf):
        self.feedback_timeout = feedback_timeout   # s
        self.history = history                     # s of joint states kept
        self.command_horizon = command_horizon     # s of commanded motion past the latest feedback
        # kept joint states (stamp, position (2,), velocity (2,))
        self._states = collections.deque()
        self._command = np.zeros(2)
        self._handed = None        # (stamp, joint position (2,)) the filter has integrated up to
        self._start = math.nan     # stamp of ``start``
        self._on_feedback = False  # whether the handed position is on the feedback's scale
        self.travelled = np.zeros(2)

    def add_joint_state(self, stamp, insertion, rotation,
                        insertion_velocity=None, rotation_velocity=None):
        """Add a joint state [s, m, rad, m/s, rad/s]; velocities are differenced when not given."""
        if self._joint is not None and stamp <= self._joint[0]:
            return                                   # out of order or repeated: keep the latest
        position = np.array([insertion, rotation], dtype=float)
        if insertion_velocity is not None and rotation_velocity is not None:
            velocity = np.array([insertion_velocity, rotation_velocity], dtype=float)
        elif self._joint is not None:
            velocity = (position - self._joint[1]) / (stamp - self._joint[0])
        else:
            velocity = np.zeros(2)
        self._states.append((stamp, position, velocity))
        while stamp - self._states[0][0] > self.history:
            self._states.popleft()

    def set_command(self, u1, u2):
        """
        Set the commanded rates [m/s, rad/s], used while there is no fresh feedback.

        A non-finite command counts as zero, as the driver refuses it and stops the drives.
        """
        finite = math.isfinite(u1) and math.isfinite(u2)
        self._command = np.array([u1, u2], dtype=float) if finite else np.zeros(2)

    def start(self, stamp):
        """Begin handing out motion at ``stamp`` (the filter's initial time)."""
        self._start = stamp
        self._handed = (stamp, np.zeros(2))
        self._on_feedback = False
        self.travelled = np.zeros(2)

    @property
    def _joint(self):
        """Return the latest joint state, or None."""
        return self._states[-1] if self._states else None

    @property
    def has_feedback(self):
        """Whether any joint state has come."""
        return self._joint is not None

    def feedback_age(self, stamp):
        """Seconds from the latest joint state to ``stamp`` (inf before any)."""
        return stamp - self._joint[0] if self._joint is not None else math.inf

    def fresh(self, stamp):
        """Whether joint feedback newer than ``stamp - feedback_timeout`` has come."""
        return self._joint is not None and stamp - self._joint[0] <= self.feedback_timeout

    def stale(self, stamp):
        """Whether joint feedback has come, but none newer than ``stamp - feedback_timeout``."""
        return self._joint is not None and not self.fresh(stamp)

    def joint_position(self, stamp, horizon=None):
        """
        Return the measured joints (insertion [m], rotation [rad]) at ``stamp``.

        None without feedback. Past the latest joint state it extrapolates with that state's
        velocity for at most ``horizon`` [s] (``feedback_timeout`` when None), and holds the
        position reached there. The node passes ``max_joint_age``, past which its state is
        invalid: a valid state's joints go on with the drives, never held short of them.
        """
        if self._joint is None:
            return None
        reach = self.feedback_timeout if horizon is None else horizon
        return self._position(min(stamp, self._joint[0] + reach))

    def covers(self, stamp):
        """Whether the kept joint states reach back to ``stamp``."""
        return bool(self._states) and self._states[0][0] <= stamp

    def state(self):
        """Return what has been handed out (for ``restore``)."""
        return self._handed, self._on_feedback, self.travelled

    def restore(self, state):
        """
        Hand out again from a ``state`` saved earlier.

        The joint states received since are kept.
        """
        self._handed, self._on_feedback, self.travelled = state

    def advance(self, stamp):
        """Constant ``(u1, u2)`` covering ``[last stamp, stamp]``; hands that motion out."""
        t0, s0 = self._handed
        dt = stamp - t0
        if dt <= 0:
            return 0.0, 0.0
        if self.fresh(stamp):
            if not self._on_feedback:
                s0 = self._position(t0)
            target = self._position(stamp)
            self._on_feedback = True
        else:
            known = self._joint[0] if self._joint is not None else self._start
            commanded = min(stamp, known + self.command_horizon) - t0
            target = s0 + self._command * max(commanded, 0.0)
        self._handed = (stamp, target)
        self.travelled = self.travelled + (target - s0)
        return tuple((target - s0) / dt)

    def _position(self, stamp):
        """Joint position at ``stamp`` from the kept joint states (see the module's docstring)."""
        states = self._states
        i = len(states) if stamp >= states[-1][0] else bisect.bisect_right(states, stamp,
                                                                           key=lambda j: j[0])
        if i > 0 and states[i - 1][0] == stamp:
            return states[i - 1][1]
        if 0 < i < len(states):
            (ta, pa, _), (tb, pb, _) = states[i - 1], states[i]
            if tb - ta <= self.feedback_timeout:
                return pa + (pb - pa) * ((stamp - ta) / (tb - ta))
        t, position, velocity = states[min(i, len(states) - 1)]
        return position + velocity * (stamp - t)
