"""
One controller update: integrate the held inputs, check termination, command.

The sequence the controller node runs on every tip-state estimate and
:func:`closed_loop.simulate` runs at its fixed rate. Batched over leading
dimensions (``shape``) for simulation; a node uses ``shape=()``.
"""
from dataclasses import replace

import numpy as np

from .laws import RotationState
from .termination import Stop, StopCriteria


class Controller:
    """
    Holds a law's :class:`RotationState`, the inserted depth and the stop reason.

    ``reason`` latches at the first non-RUNNING :class:`Stop` code; stopped
    needles get zero inputs. The node may overwrite ``depth`` and the state's
    theta with measured joint positions (``set_measured``).
    """

    def __init__(self, law, criteria=StopCriteria(), shape=()):
        self.law, self.criteria = law, criteria
        self.state = RotationState.zeros(shape)
        self.depth = np.zeros(shape)
        self.reason = np.zeros(shape, dtype=int)
        self._held = None                   # (t, u1, u2) of the previous update

    def set_measured(self, depth, theta):
        """
        Replace the integrated depth [m] and rotation theta [rad] by measurements.

        The measurements hold at the time of the next :meth:`update`, which uses
        them as they are: it does not add the held inputs over the interval
        since the previous update on top (that would count the motion twice).
        """
        self.depth = np.asarray(depth, dtype=float)
        self.state = replace(self.state, theta=np.asarray(theta, dtype=float))
        self._held = None

    def update(self, t, e, desired_speed=0.0):
        """
        Return the inputs ``(u1, u2)`` to hold from time ``t`` [s].

        For error ``e`` (eq. 2) [m].
        """
        if self._held is not None:
            t0, u1, u2 = self._held
            self.depth = self.depth + u1 * (t - t0)
            self.state = self.state.integrated(u2, t - t0)      # eq. (20)
        running = self.reason == int(Stop.RUNNING)
        self.reason = np.where(running, self.criteria.check(e, self.depth), self.reason)
        running = self.reason == int(Stop.RUNNING)
        u1, u2, self.state = self.law.command(e, self.state, desired_speed)
        u1, u2 = np.where(running, u1, 0.0), np.where(running, u2, 0.0)
        self._held = (t, u1, u2)
        return u1, u2
