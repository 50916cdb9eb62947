"""
Fixed-rate closed-loop simulation of a law on model (1), batched over runs.

At each controller update (every ``1/rate`` s) the tip pose is sensed
(perfectly, or through an injected ``sense`` function), the error (2) to the
reference is formed and :meth:`Controller.update` is called; its inputs are
held until the next update while the plant moves exactly (closed form
(7)-(9), ``needle_model.propagate``). This is the sampled-data loop of the
controller node, except that a run stops at its stop event, not at the first
update past it: the paper's runs end at the ``e_z = 0`` crossing (Sec. V-F,
VI), which an update can pass by up to ``lambda1 / rate``.
"""
from dataclasses import dataclass, replace

from needle_model.unicycle import propagate, tip_error
import numpy as np

from .controller import Controller
from .termination import Stop, StopCriteria

STOP_BISECTIONS = 40    # a stop is located to 2^-40 of the update interval


def fixed_target(p_d):
    """Return the reference for a fixed target point ``p_d`` [m]: ``t -> (p_d, 0)``."""
    p_d = np.asarray(p_d, dtype=float)
    return lambda t: (p_d, np.zeros_like(p_d))


@dataclass(frozen=True)
class History:
    """Per-update records, leading dimension = update index."""

    t: np.ndarray       # (n,) [s]
    p: np.ndarray       # (n, ..., 3) true tip position [m]
    p_d: np.ndarray     # (n, ..., 3) reference [m]
    e: np.ndarray       # (n, ..., 3) true error (2) [m]
    u1: np.ndarray      # (n, ...) [m/s]
    u2: np.ndarray      # (n, ...) [rad/s]
    theta: np.ndarray   # (n, ...) total rotation (20) at the update [rad]


@dataclass(frozen=True)
class Result:
    """Outcome per run (batch shape ``...``)."""

    reason: np.ndarray      # Stop codes; RUNNING if the duration ran out
    t_stop: np.ndarray      # [s]
    e: np.ndarray           # true error (2) at the stop [m]
    depth: np.ndarray       # inserted length [m]
    theta_peak: np.ndarray  # max |theta| over the run [rad]
    r: np.ndarray
    p: np.ndarray
    history: History | None


def _stop_time(criteria, k, r, p, u1, u2, dt, t0, depth, p_d, sense):
    """
    First time ``tau`` in ``(0, dt]`` after ``t0`` at which ``criteria`` stop each run.

    Bisection on the stop test along the exact motion from ``(r, p)`` under the
    held inputs, the reference held at ``p_d`` (the value the stopping update
    saw); the tested quantities (``e_z``, ``||e||``, depth) are monotone over one
    interval.
    """
    lo, hi = np.zeros(np.shape(u1)), np.full(np.shape(u1), dt)
    for _ in range(STOP_BISECTIONS):
        mid = 0.5 * (lo + hi)
        r_mid, p_mid = propagate(r, p, u1, u2, k, mid)
        e = tip_error(*((r_mid, p_mid) if sense is None else sense(t0 + mid, r_mid, p_mid)), p_d)
        stop = criteria.check(e, depth + u1 * mid) != int(Stop.RUNNING)
        lo, hi = np.where(stop, lo, mid), np.where(stop, mid, hi)
    return hi


def simulate(law, k, r0, p0, reference, duration, rate=1000.0,
             criteria=StopCriteria(), sense=None, record=False):
    """
    Run ``law`` on needles of curvature ``k`` [1/m] from poses ``(r0, p0)``.

    ``reference(t) -> (p_d, p_d_dot)`` (see :func:`fixed_target`), broadcast
    against the batch; ``sense(t, r, p) -> (r_sensed, p_sensed)`` injects
    sensing (default: perfect), a function of its arguments (stops are located
    by calling it between updates, ``t`` then one time per run). Runs stop per
    ``criteria`` (at the event, :func:`_stop_time`) or at ``duration`` [s].
    """
    r, p = np.asarray(r0, dtype=float), np.asarray(p0, dtype=float)
    shape = p.shape[:-1]
    controller = Controller(law, criteria, shape)
    t_stop = np.full(shape, float(duration))
    e_stop = np.full(shape + (3,), np.nan)
    theta_peak = np.zeros(shape)
    rows, held = [], None     # held: pose and inputs at the previous update
    dt = 1 / rate
    steps = int(round(duration * rate))
    for i in range(steps + 1):
        t = i * dt
        p_d, v_d = reference(t)
        e_true = tip_error(r, p, p_d)
        e = e_true if sense is None else tip_error(*sense(t, r, p), p_d)
        was_running = controller.reason == int(Stop.RUNNING)
        depth, theta = controller.depth, controller.state.theta
        u1, u2 = controller.update(t, e, np.linalg.norm(v_d, axis=-1))
        stopped = was_running & (controller.reason != int(Stop.RUNNING))
        t_event = t
        if held is not None and stopped.any():
            r_held, p_held, u1_held, u2_held = held
            tau = np.where(stopped, _stop_time(criteria, k, *held, dt, t - dt, depth, p_d, sense),
                           dt)
            r_event, p_event = propagate(r_held, p_held, u1_held, u2_held, k, tau)
            r = np.where(stopped[..., None, None], r_event, r)
            p = np.where(stopped[..., None], p_event, p)
            e_true = tip_error(r, p, p_d)
            t_event = t - dt + tau
            controller.depth = np.where(stopped, depth + u1_held * tau, controller.depth)
            controller.state = replace(controller.state, theta=np.where(
                stopped, theta + u2_held * tau, controller.state.theta))
        theta_peak = np.maximum(theta_peak, np.abs(controller.state.theta))
        t_stop = np.where(stopped, t_event, t_stop)
        e_stop = np.where(stopped[..., None], e_true, e_stop)
        if i == steps or not (controller.reason == int(Stop.RUNNING)).any():
            break
        if record:
            rows.append((t, p, np.broadcast_to(p_d, p.shape), e_true, u1, u2,
                         controller.state.theta))
        held = r, p, u1, u2
        r, p = propagate(r, p, u1, u2, k, dt)
    running = controller.reason == int(Stop.RUNNING)
    e_stop = np.where(running[..., None], e_true, e_stop)
    history = History(*(np.array(column) for column in zip(*rows))) if record else None
    return Result(controller.reason, t_stop, e_stop, controller.depth, theta_peak, r, p, history)
