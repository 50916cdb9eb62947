"""
Whether a goal may start as far as the tracker's registration goes.

Targets are given in ``needle_base``, the initial tip frame (Rucker et al.
2013, Sec. IX-B), which the tracker node registers its own frame to from the
needle at rest (``Registration``, ``~/register``). Once a goal has moved the
needle the registration no longer names the tip frame the next goal starts
from, so a registration must be taken after the end of the previous goal: a
goal is refused (NOT_REGISTERED) without one. Goals refused before any motion
leave the registration standing. Times are seconds of the graph's clock.
"""
import math
from typing import Optional


class RegistrationWatch:
    """The latest registration (its stamp and frame) and the end of the last goal that moved."""

    def __init__(self, frame: str):
        self.frame = frame                  # the frame a registration must register: needle_base
        self._taken = None                  # (stamp [s], child frame) of the latest registration
        self._moved_until = -math.inf       # end of the last goal that started [s]

    def on_registration(self, stamp: float, child_frame: str) -> None:
        self._taken = (stamp, child_frame)

    def on_goal_end(self, t_end: float) -> None:
        """Record the end ``t_end`` of a goal that started (and so may have moved the needle)."""
        self._moved_until = max(self._moved_until, t_end)

    def problem(self) -> Optional[str]:
        """Say why no goal may start now (None: the latest registration is usable)."""
        if self._taken is None:
            return 'no registration of the tracker to needle_base received'
        stamp, child = self._taken
        if child != self.frame:
            return f"the latest registration is of frame '{child}', not '{self.frame}'"
        if not stamp > self._moved_until:
            return (f'the latest registration was taken {self._moved_until - stamp:.3f} s before '
                    'the previous goal ended: the needle moved since')
        return None
