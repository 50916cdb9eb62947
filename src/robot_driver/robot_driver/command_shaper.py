"""
Commands (u1 m/s, u2 rad/s) -> drive target velocities: limits, soft travel limits, watchdog.

Pure and clock-free: every call takes ``now`` (s, monotonic), so the master
calls it from its SYNC cycle and tests call it with chosen times.
"""
from dataclasses import dataclass
import math
from typing import Optional, Sequence, Tuple

Pair = Tuple[float, float]


@dataclass(frozen=True)
class AxisLimits:
    max_velocity: float
    max_acceleration: float
    min_position: float = -math.inf
    max_position: float = math.inf


@dataclass(frozen=True)
class CommandResult:
    """What a command became: per axis (insertion, rotation), SI units."""

    requested: Pair
    target: Pair                     # target velocities now written to the drives
    velocity_clamped: Tuple[bool, bool]
    acceleration_limited: Tuple[bool, bool]
    soft_limited: Tuple[bool, bool]  # slowed or stopped by a travel limit
    enabled: bool                    # False: drives not enabled, target zero


def stopping_speed(distance: float, deceleration: float, reaction_time: float) -> float:
    """
    Highest speed that can still stop within ``distance``.

    ``reaction_time`` at speed, then braking.
    """
    if distance <= 0.0:
        return 0.0
    ar = deceleration * reaction_time
    return math.sqrt(ar * ar + 2.0 * deceleration * distance) - ar


class CommandShaper:
    """Shapes the two axes' commands into targets, at each command and on every cycle."""

    def __init__(self, limits: Sequence[AxisLimits], timeout: float, feedback_age: float,
                 period: float):
        """``feedback_age``: how old positions may be; ``period``: time to the next update (s)."""
        self.limits = tuple(limits)
        self.timeout = timeout
        self.feedback_age = feedback_age
        self.period = period
        self.requested = [0.0] * len(self.limits)
        self.target = [0.0] * len(self.limits)
        self._t_command = -math.inf
        self._t_update = None

    @property
    def watchdog_deadline(self) -> float:
        """When the watchdog will zero the request (inf when it is zero already)."""
        return self._t_command + self.timeout if any(self.requested) else math.inf

    def check_watchdog(self, now: float) -> bool:
        """Zero the request when no command came for ``timeout``; True when it did so now."""
        if now >= self.watchdog_deadline:
            self.requested = [0.0] * len(self.limits)
            return True
        return False

    def command(self, velocities: Pair, now: float, positions: Pair, enabled: bool,
                actual: Optional[Pair] = None) -> CommandResult:
        """Shape a new command [m/s, rad/s]; return the shaped targets."""
        self.requested = [float(v) for v in velocities]
        self._t_command = now
        return self.update(now, positions, enabled, actual)

    def stop(self) -> None:
        """Zero request and target at once (drives halted or disabled)."""
        self.requested = [0.0] * len(self.limits)
        self.target = [0.0] * len(self.limits)

    def update(self, now: float, positions: Pair, enabled: bool,
               actual: Optional[Pair] = None) -> CommandResult:
        """
        Re-shape the current request with the latest positions (m, rad).

        Also with the actual velocities (m/s, rad/s) fed back with them, if given.
        """
        self.check_watchdog(now)
        dt = 0.0 if self._t_update is None else max(0.0, now - self._t_update)
        self._t_update = now
        actual = actual if actual is not None else self.target
        flags = []
        for i, (lim, position) in enumerate(zip(self.limits, positions)):
            goal = self.requested[i] if enabled else 0.0
            speed = min(abs(goal), lim.max_velocity)
            clamped = speed < abs(goal)
            # Room left in the direction of motion: from the fed-back position, less the way the
            # axis has gone since at its current speed (the faster of target and actual, as a
            # drive may lag or overshoot the target). stopping_speed then leaves one cycle at
            # speed and the braking distance v^2 / (2 a) at the limit's deceleration.
            direction = 1.0 if goal > 0 else -1.0
            limit = lim.max_position if goal > 0 else lim.min_position
            current = max(direction * self.target[i], direction * actual[i], 0.0)
            room = direction * (limit - position) - current * self.feedback_age
            cap = stopping_speed(room, lim.max_acceleration, self.period)
            soft = speed > cap
            goal = math.copysign(min(speed, cap), goal)
            if enabled:
                step = lim.max_acceleration * dt
                target = min(max(goal, self.target[i] - step), self.target[i] + step)
            else:
                target = 0.0
            self.target[i] = target
            flags.append((clamped, target != goal, soft))
        clamped, accel, soft = zip(*flags)
        return CommandResult(tuple(self.requested), tuple(self.target), clamped, accel, soft,
                             enabled)
