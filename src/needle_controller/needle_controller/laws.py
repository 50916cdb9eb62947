"""
Sliding-mode steering laws (5), (19), (21), (22).

Every law maps the tip-frame error ``e`` of eq. (2) (``(..., 3)``, metres) and
a :class:`RotationState` to a :class:`Command` ``(u1, u2, state)``: insertion
speed u1 [m/s] and axial rotation speed u2 [rad/s]. None of them uses the
needle curvature k. Speed limits hold by construction:

- (5), (19), (21): ``u1 = lambda1``, ``|u2| <= lambda2``.
- (22): ``0 <= u1 <= u1_max`` and ``|u2| <= (lambda2 / lambda1) u1_max``.

All laws broadcast over leading dimensions of ``e`` and of the state.
"""
from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from .sliding_surface import sigma, switching


@dataclass(frozen=True)
class RotationState:
    """
    The state a law carries between updates.

    ``theta``: total base rotation [rad], eq. (20); ``limiting``: the
    hysteresis switch W of law (21) (True = unwinding). Laws (5), (19), (22)
    pass it through unchanged; keeping theta for them too reports the total
    rotation. The holder integrates theta with :meth:`integrated` after each
    hold interval (or replaces it by the measured rotation joint angle).
    """

    theta: np.ndarray = 0.0
    limiting: np.ndarray = False

    @classmethod
    def zeros(cls, shape=()):
        """Return the state at t = 0 (theta = 0, W = 0), for a batch of ``shape``."""
        return cls(np.zeros(shape), np.zeros(shape, dtype=bool))

    def integrated(self, u2, dt):
        """``theta + u2 dt``: eq. (20) over ``dt`` seconds of constant ``u2``."""
        return replace(self, theta=self.theta + np.asarray(u2, dtype=float) * dt)


class Command(NamedTuple):
    """Inputs of model (1) and the law's state after this update."""

    u1: np.ndarray
    u2: np.ndarray
    state: RotationState


def _require(condition, message):
    if not np.all(condition):
        raise ValueError(message)


@dataclass(frozen=True)
class SlidingModeLaw:
    """
    ``u1 = lambda1``, ``u2 = lambda2 sign(sigma)``.

    Law (5) when ``epsilon == 0``, law (19) (linear ``lambda2 sigma / epsilon`` inside ``|sigma| <=
    epsilon``) otherwise.
    """

    lambda1: float          # insertion speed [m/s]
    lambda2: float          # rotation speed limit [rad/s]
    epsilon: float = 0.0    # boundary layer thickness [rad]

    def __post_init__(self):
        _require(np.asarray(self.lambda1) > 0, f'lambda1 must be > 0 m/s, got {self.lambda1}')
        _require(np.asarray(self.lambda2) > 0, f'lambda2 must be > 0 rad/s, got {self.lambda2}')
        _require(0 <= self.epsilon <= np.pi, f'epsilon must be in [0, pi] rad, got {self.epsilon}')

    def command(self, e, state, desired_speed=0.0):
        """Command for error ``e``; ``desired_speed`` is only used by law (22)."""
        u2 = self.lambda2 * switching(sigma(e), self.epsilon)
        return Command(np.broadcast_to(self.lambda1, u2.shape).astype(float), u2, state)


@dataclass(frozen=True)
class RotationLimitedLaw:
    """
    Law (21): law (19) while W = 0; unwind at ``-lambda2 sign(theta)`` while W = 1.

    W is set when ``|theta| > theta_max`` and cleared when ``|theta| < alpha``
    (hysteresis), evaluated on the state's theta at each update. With a hold
    interval dt, ``|theta|`` never exceeds ``theta_max + lambda2 dt``. The error
    bound (14) is not guaranteed for this law (Sec. VIII-B).
    """

    base: SlidingModeLaw
    theta_max: float        # [rad]
    alpha: float            # [rad]

    def __post_init__(self):
        _require(0 < self.alpha < self.theta_max,
                 f'need 0 < alpha < theta_max, got alpha={self.alpha}, '
                 f'theta_max={self.theta_max} rad')

    def command(self, e, state, desired_speed=0.0):
        """Command for error ``e`` and the updated switch W in the returned state."""
        magnitude = np.abs(state.theta)
        limiting = np.where(magnitude > self.theta_max, True,
                            np.where(magnitude < self.alpha, False, state.limiting))
        free = self.base.command(e, state)
        unwind = -self.base.lambda2 * np.sign(state.theta)
        u2 = np.where(limiting, unwind, free.u2)
        return Command(np.broadcast_to(free.u1, u2.shape), u2, replace(state, limiting=limiting))


@dataclass(frozen=True)
class TrackingLaw:
    """
    Law (22) for a moving desired point ``p_d(t)``.

    ``u1 = ||p_d_dot|| + k_p e_z`` clipped to ``[0, u1_max]`` (the law never
    retracts the needle, so ``|u1| = u1``); ``u2 = (lambda2/lambda1) s(sigma) u1``
    with the boundary-layer switching term of (19) (``epsilon = 0``: pure sign),
    as the paper's Fig. 3 simulation uses. lambda1, lambda2 only set the ratio
    of rotation to insertion; ``u1_max`` is the insertion speed limit.
    """

    lambda1: float          # [m/s]
    lambda2: float          # [rad/s]
    k_p: float              # proportional gain on e_z [1/s]
    u1_max: float           # insertion speed limit [m/s]
    epsilon: float = 0.0    # [rad]

    def __post_init__(self):
        SlidingModeLaw(self.lambda1, self.lambda2, self.epsilon)   # same checks
        _require(np.asarray(self.k_p) >= 0, f'k_p must be >= 0 1/s, got {self.k_p}')
        _require(np.asarray(self.u1_max) > 0, f'u1_max must be > 0 m/s, got {self.u1_max}')

    def command(self, e, state, desired_speed=0.0):
        """Command for error ``e`` with feed-forward ``desired_speed = ||p_d_dot||`` [m/s]."""
        e = np.asarray(e, dtype=float)
        u1 = np.clip(desired_speed + self.k_p * e[..., 2], 0.0, self.u1_max)
        u2 = self.lambda2 / self.lambda1 * switching(sigma(e), self.epsilon) * u1
        return Command(u1, u2, state)
