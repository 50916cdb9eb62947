"""
What a trial achieved, computed from its bag alone (so any bag gives the same report).

Point goals (Tables I-III): the true final error is the distance from the
true tip (sim_plant/ground_truth) to the true target (sim_plant/target_truth
when it moves) once the needle has stopped; the sensed error is what the
estimator believed (estimator/tip_state) against the target the controller
used. The insertion time runs from the first to the last command with
u1 > 0. Trajectory goals (eq. 24): RMS of the true and sensed tracking errors
after the first ``settle`` seconds, p_d(t) counted from the first STEERING
status.
"""
from dataclasses import asdict, dataclass
from typing import Optional

from needle_bag_tools.interface_types import import_message_class
from needle_common import topics
from needle_common.conversions import frame, stamp_to_sec, xyz
from needle_model.so3 import log_so3
from needle_steering_msgs.msg import ControllerStatus
import numpy as np
from rclpy.serialization import deserialize_message
from rosbags.rosbag2 import Reader

TOPICS = (topics.GROUND_TRUTH, topics.TIP_STATE, topics.NEEDLE_COMMAND, topics.CONTROLLER_STATUS,
          topics.CONTROLLER_TARGET, topics.TARGET_TRUTH, topics.TRACKER_SAMPLE)


def read_bag(path, wanted=TOPICS, namespace='/') -> dict:
    """
    {topic: [msg, ...]} in recording order, deserialised into the ROS message classes.

    ``wanted``: relative names (``topics``), recorded in the graph's ``namespace``.
    """
    out = {t: [] for t in wanted}
    names = {topics.qualified(t, namespace): t for t in wanted}
    with Reader(path) as reader:
        conns = [c for c in reader.connections if c.topic in names]
        classes = {c.id: import_message_class(c.msgtype) for c in conns}
        for conn, _, raw in reader.messages(connections=conns):
            out[names[conn.topic]].append(deserialize_message(bytes(raw), classes[conn.id]))
    return out


def series(msgs, value):
    """Return (times [s], values) of stamped messages."""
    t = np.array([stamp_to_sec(m.header.stamp) for m in msgs])
    return t, np.array([value(m) for m in msgs])


@dataclass
class TrialMetrics:
    true_error: float              # m
    sensed_error: float            # m
    insertion_time: float          # s
    insertion_depth: float         # m, true
    target_displacement: float = 0.0      # m, how far the target moved
    invalid_tip_states: float = 0.0       # fraction of the tip states invalid while steering
    rms_true_tracking: Optional[float] = None    # m (trajectory)
    rms_sensed_tracking: Optional[float] = None  # m (trajectory)

    def as_dict(self):
        return asdict(self)


def _insertion_time(bag):
    moving = moving_commands(bag)
    return float(moving[-1] - moving[0]) if len(moving) else 0.0


def point_metrics(bag, target) -> TrialMetrics:
    """
    Return the final errors of a point goal with ``target`` [m].

    The target is the initial one if it moves.
    """
    truth, est = bag[topics.GROUND_TRUTH], [m for m in bag[topics.TIP_STATE] if m.valid]
    if not truth or not est:
        raise ValueError('the bag has no ground truth or no valid tip state')
    targets = bag[topics.TARGET_TRUTH]
    true_target = xyz(targets[-1].point) if targets else np.asarray(target)
    used_target = xyz(bag[topics.CONTROLLER_TARGET][-1].point) if bag[topics.CONTROLLER_TARGET] \
        else np.asarray(target)
    moved = np.linalg.norm(true_target - xyz(targets[0].point)) if targets else 0.0
    return TrialMetrics(
        true_error=float(np.linalg.norm(xyz(truth[-1].pose.position) - true_target)),
        sensed_error=float(np.linalg.norm(xyz(est[-1].pose.position) - used_target)),
        insertion_time=_insertion_time(bag), insertion_depth=float(truth[-1].insertion_depth),
        target_displacement=float(moved), invalid_tip_states=invalid_while_steering(bag))


def invalid_while_steering(bag) -> float:
    """
    Return the fraction of tip states that were invalid while the controller steered.

    From its first STEERING status to its last; each such state made the goal
    hold (zero command), so a goal that fell behind shows here why.
    """
    steering = [stamp_to_sec(m.header.stamp) for m in bag[topics.CONTROLLER_STATUS]
                if m.state == ControllerStatus.STATE_STEERING]
    if not steering:
        return 0.0
    valid = [m.valid for m in bag[topics.TIP_STATE]
             if steering[0] <= stamp_to_sec(m.header.stamp) <= steering[-1]]
    return 1.0 - float(np.mean(valid)) if valid else 0.0


def moving_commands(bag):
    """Stamps [s] of the insertion commands (u1 > 0), in order."""
    return np.array([stamp_to_sec(m.header.stamp) for m in bag[topics.NEEDLE_COMMAND]
                     if m.u1 > 0])


def _insertion_window(bag):
    """Stamps [s] of the first and the last insertion command."""
    moving = moving_commands(bag)
    if not len(moving):
        raise ValueError('the bag has no insertion command')
    return moving[0], moving[-1]


def estimate_errors(bag, from_depth=0.04):
    """
    (roll errors [rad], relative curvature errors) of the valid tip states while inserting.

    Each state is held against the ground truth at its stamp (the first truth not before it).
    The roll error is the rotation from the estimated tip frame to the true one about the
    needle axis (the part a 5-DOF sample does not measure); the curvature errors, k of the
    state over the truth's local k less 1, are those from ``from_depth`` [m] of true insertion
    on (an online k needs insertion to converge).
    """
    truth = bag[topics.GROUND_TRUTH]
    if not truth:
        raise ValueError('the bag has no ground truth')
    start, end = _insertion_window(bag)
    t = np.array([stamp_to_sec(m.header.stamp) for m in truth])
    roll, curvature = [], []
    for m in bag[topics.TIP_STATE]:
        stamp = stamp_to_sec(m.header.stamp)
        if not (m.valid and start <= stamp <= end):
            continue
        true = truth[min(int(np.searchsorted(t, stamp)), len(t) - 1)]
        roll.append(abs(log_so3(frame(m.pose)[0].T @ frame(true.pose)[0])[2]))
        if true.insertion_depth >= from_depth:
            curvature.append(m.curvature / true.curvature - 1.0)
    return np.array(roll), np.array(curvature)


def target_motion(bag):
    """
    Displacement of the true target against time, over the insertion (Fig. 8).

    Return (t [s] since the first insertion command, |q(t) - q(0)| [m] from
    where the target was then, stop [s]): the time axis of :func:`point_errors`.
    """
    t0, stop = _insertion_window(bag)
    t, q = series(bag[topics.TARGET_TRUTH], lambda m: xyz(m.point))
    if not len(t):
        raise ValueError('the bag has no target ground truth')
    start = np.array([np.interp(t0, t, q[:, k]) for k in range(3)])
    keep = (t >= t0) & (t <= stop)
    return t[keep] - t0, np.linalg.norm(q[keep] - start, axis=1), stop - t0


def point_errors(bag, target):
    """
    Error against time of a point goal, from its first insertion command on.

    Return (t [s], true |e| [m], t [s], sensed |e| [m], stop [s]): the true tip
    against the true target (it moves in Table III), the controller's sensed
    norm of (2), and the time of the last insertion command. Both series end at
    the stop; what follows it is the needle at rest.
    """
    t0, stop = _insertion_window(bag)
    t, p = series(bag[topics.GROUND_TRUTH], lambda m: xyz(m.pose.position))
    targets = bag[topics.TARGET_TRUTH]
    if targets:
        tt, q = series(targets, lambda m: xyz(m.point))
        goal = np.column_stack([np.interp(t, tt, q[:, k]) for k in range(3)])
    else:
        goal = np.asarray(target, dtype=float)
    true = np.linalg.norm(p - goal, axis=-1)
    ts, sensed = series(bag[topics.CONTROLLER_STATUS], lambda m: m.error_norm)
    keep = (t >= t0) & (t <= stop)
    keep_s = (ts >= t0) & (ts <= stop) & np.isfinite(sensed) & (sensed > 0)
    return t[keep] - t0, true[keep], ts[keep_s] - t0, sensed[keep_s], stop - t0


def trajectory_start(bag) -> float:
    """Time [s] of the first STEERING status: t = 0 of p_d(t)."""
    for m in bag[topics.CONTROLLER_STATUS]:
        if m.state == ControllerStatus.STATE_STEERING:
            return stamp_to_sec(m.header.stamp)
    raise ValueError('the controller never reported STEERING')


def tracking_errors(bag, trajectory, source=topics.GROUND_TRUTH):
    """(t since start [s], |p - p_d(t)| [m]) over the trajectory's duration."""
    t0 = trajectory_start(bag)
    msgs = [m for m in bag[source] if getattr(m, 'valid', True)]
    t, p = series(msgs, lambda m: xyz(m.pose.position))
    keep = (t >= t0) & (t <= t0 + trajectory.duration)
    tt = t[keep] - t0
    return tt, np.linalg.norm(p[keep] - trajectory.position(tt), axis=1)


def trajectory_metrics(bag, trajectory, settle=2.0) -> TrialMetrics:
    """RMS tracking errors after ``settle`` s, and the final errors."""
    rms = []
    for source in (topics.GROUND_TRUTH, topics.TIP_STATE):
        t, err = tracking_errors(bag, trajectory, source)
        rms.append(float(np.sqrt(np.mean(err[t >= settle] ** 2))))
    final = point_metrics(bag, trajectory.position(trajectory.duration))
    final.rms_true_tracking, final.rms_sensed_tracking = rms
    return final
