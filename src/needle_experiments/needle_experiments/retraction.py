"""
Backing the needle out along its path: insertion only, no rotation, to a depth.

With u2 = 0 the base does not turn, so the shaft slides back along the path
it cut (model (1) run with u1 < 0 retraces the arc; Rucker et al. 2013,
Sec. II). The rule: command ``-speed`` until the insertion joint is within
the distance one ``lead`` of travel covers from the stop depth (the delay from
a joint state to a command taking effect), then zero. Positions are the
insertion joint [m], speeds [m/s], times [s].
"""
import math
from typing import Optional

DEFAULT_SPEED = 0.002   # [m/s]
MAX_SPEED = 0.005       # [m/s]: the paper's insertion speed lambda1 (Sec. IX-B)
LEAD = 0.02             # [s]: a joint state to a command taking effect (two driver cycles)
SLACK = 2.0             # [s] a retraction may take beyond distance / speed, times SLOWER
SLOWER = 1.5            # the retraction may run this much slower than commanded


def speed_problem(speed: float) -> Optional[str]:
    """Say why ``speed`` [m/s] is no retraction speed (None: it is)."""
    if not (math.isfinite(speed) and 0.0 < speed <= MAX_SPEED):
        return f'speed {speed!r} m/s: must be in (0, {MAX_SPEED:g}] m/s'
    return None


class Retraction:
    """Retract the insertion joint to ``target`` [m] at ``speed`` [m/s]."""

    def __init__(self, target: float, speed: float, lead: float = LEAD):
        self.target, self.speed, self.lead = target, speed, lead

    def problem(self, position: float) -> Optional[str]:
        """Say why the needle at ``position`` [m] cannot back out to the target (None: it can)."""
        if not (math.isfinite(position) and math.isfinite(self.target)):
            return f'positions must be finite (joint {position!r} m, target {self.target!r} m)'
        if self.target > position + self.speed * self.lead:
            return (f'target depth {self.target * 1e3:.1f} mm is deeper than the needle '
                    f'({position * 1e3:.1f} mm): retract only backs out')
        return None

    def reached(self, position: float) -> bool:
        """Whether the needle at ``position`` [m] is to stop: within one lead of the target."""
        return position <= self.target + self.speed * self.lead

    def command(self, position: float) -> float:
        """Return the insertion speed u1 [m/s] for the needle at ``position`` [m] (u2 is 0)."""
        return 0.0 if self.reached(position) else -self.speed

    def time_limit(self, start: float) -> float:
        """Return the time [s] a retraction from ``start`` [m] may take before it is stuck."""
        return SLOWER * max(start - self.target, 0.0) / self.speed + SLACK
