"""
The controller node as its own process.

Steering in closed loop, refusals, stale/NaN states, cancel.

The test process plays estimator, driver, tracker and experiment runner: an
ideal plant (model (1) stepped at 100 Hz with ``needle_model.unicycle.propagate``
and the latest received command) publishes TipState on /estimator/tip_state, a
fake driver publishes its joints and DriverStatus, Registrations are published
as the tracker does, and an ActionClient sends Steer goals. The rig tools run
as their installed executables against the same. Every test waits for
discovery before acting.
"""
import math
from pathlib import Path
import re
import signal
import subprocess
import threading
import time

from action_msgs.msg import GoalStatus
from geometry_msgs.msg import PointStamped
from needle_common import topics
from needle_common.conversions import point, pose, sec_to_stamp, stamp_to_sec, vector3
from needle_common.qos import LATCHED, STREAM
from needle_controller.error_bound import error_bound
from needle_controller.reachability import check_target
from needle_experiments.node_processes import command, NodeProcess, ros_env, wait_for
from needle_model.unicycle import propagate, tip_error
from needle_steering_msgs.action import Steer
from needle_steering_msgs.msg import (
    ControllerStatus, DriverStatus, NeedleCommand, Registration, TipState, TrajectoryPoint)
import numpy as np
import pytest
from rclpy.action import ActionClient
from rclpy.qos import DurabilityPolicy
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
import yaml

REPO = Path(__file__).resolve().parents[1]   # the checkout (tests only)

K = 1 / 0.128                                   # phantom curvature [1/m]
TABLE_I_TARGET = [0.020, -0.020, 0.085]         # Table I, trial 3 [m]
# 4x the Sec. IX-B speeds, same ratio lambda2/lambda1; sampled layer 8 pi / 100 Hz / 10 deg = 1.44
# < 2
FAST = {'lambda1': 0.02, 'lambda2': 8 * math.pi}
PERIOD = 0.01                                   # controller timer period at rate 100 Hz [s]
STATE_TIMEOUT = 0.1
SLACK = 0.015                                   # executor and DDS delivery jitter allowed [s]
R = Steer.Result


class Plant:
    """
    Ideal needle at 100 Hz: propagates model (1) with the latest command, publishes TipState.

    While the needle is commanded to move, each step waits (at most ``REPLY_WAIT``) for the
    controller's reply to the previous state (a command stamped after it), so that the loop is
    the sampled loop with one step of delay however loaded the machine is. With ``real_time``
    set, each step propagates over the wall time since the previous state instead of 1/rate
    (for trajectories, whose p_d(t) runs on the clock).
    """

    REPLY_WAIT = 0.05

    def __init__(self, harness, rate=100.0, curvature=K):
        self.h, self.dt, self.k = harness, 1.0 / rate, curvature
        self.r, self.p = np.eye(3), np.zeros(3)
        self.depth = self.theta = 0.0
        self.theta_peak = 0.0                   # largest abs(theta) so far [rad]
        self.running = threading.Event()
        self.corrupt = None                     # None | 'nan' | 'invalid'
        self.real_time = False
        self.sent = []                          # (time, corrupt) of every published state
        self._stop = False
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def start(self):
        self.running.set()

    def pause(self):
        """Stop stepping and publishing; return the time of the last published state."""
        self.running.clear()
        time.sleep(2 * self.dt)
        return self.sent[-1][0]

    def close(self):
        self._stop = True
        self._thread.join(1.0)

    def _run(self):
        next_t = time.monotonic()
        while not self._stop:
            next_t += self.dt
            time.sleep(max(0.0, next_t - time.monotonic()))
            if not self.running.is_set():
                continue
            if self.h.latest_command() != (0.0, 0.0) and self.sent:
                last = self.sent[-1][0]
                end = time.monotonic() + self.REPLY_WAIT
                while self.h.commands[-1][3] < last and time.monotonic() < end:
                    time.sleep(0.0005)
                next_t = max(next_t, time.monotonic())
            u1, u2 = self.h.latest_command()
            dt = (min(time.time() - self.sent[-1][0], 0.1) if self.real_time and self.sent
                  else self.dt)
            self.r, self.p = propagate(self.r, self.p, u1, u2, self.k, dt)
            self.depth += u1 * dt
            self.theta += u2 * dt
            self.theta_peak = max(self.theta_peak, abs(self.theta))
            self.publish()

    def publish(self):
        msg = TipState(pose=pose(self.r, self.p), insertion_depth=self.depth, theta=self.theta,
                       curvature=K, valid=self.corrupt != 'invalid')
        if self.corrupt == 'nan':
            msg.pose.position.x = math.nan
        now = time.time()
        msg.header.stamp = sec_to_stamp(now)
        msg.header.frame_id = topics.BASE_FRAME
        self.h.tip_pub.publish(msg)
        self.sent.append((now, self.corrupt))

    def error(self, target):
        return tip_error(self.r, self.p, target)


class FakeDriver:
    """
    The driver's side the controller watches.

    The plant's joints at 100 Hz, DriverStatus at 10 Hz; ``enabled`` and ``silent`` change what it
    says.
    """

    def __init__(self, harness):
        self.h = harness
        self.enabled = True
        self.silent = threading.Event()
        self._stop = False
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        n = 0
        while not self._stop:
            time.sleep(0.01)
            if self.silent.is_set():
                continue
            plant = self.h.plant
            js = JointState(name=[topics.INSERTION_JOINT, topics.ROTATION_JOINT],
                            position=[plant.depth, plant.theta])
            js.header.stamp = sec_to_stamp(time.time())
            self.h.joint_pub.publish(js)
            if n % 10 == 0:
                status = DriverStatus(motion_enabled=self.enabled, lifecycle='active',
                                      reason='' if self.enabled else 'insertion: FAULT')
                status.header.stamp = js.header.stamp
                self.h.driver_pub.publish(status)
            n += 1

    def close(self):
        self._stop = True
        self._thread.join(1.0)


class Harness:
    """The controller node process plus the test's publishers, subscribers and action client."""

    def __init__(self, test_node, domain_id, tmp_path, plant_curvature=K, **params):
        values = yaml.safe_load((REPO / 'config' / 'needle_controller.yaml').read_text())
        # the tests that register say so; the others publish no Registration
        params = {'require_registration': False, **params}
        values['needle_controller']['ros__parameters'].update(params)
        path = tmp_path / 'controller.yaml'
        path.write_text(yaml.safe_dump(values))
        self.log = tmp_path / 'controller.log'
        self.proc = NodeProcess('needle_controller', 'controller_node', domain_id, params=path,
                                log_path=self.log)
        node = self.node = test_node.node
        self.commands = []                      # (receipt time, u1, u2, header stamp)
        self.statuses = []                      # (receipt time, ControllerStatus)
        self.feedback = []
        self.tip_pub = node.create_publisher(TipState, topics.TIP_STATE, STREAM)
        self.target_pub = node.create_publisher(PointStamped, topics.CONTROLLER_TARGET, STREAM)
        self.joint_pub = node.create_publisher(JointState, topics.JOINT_STATES, STREAM)
        self.driver_pub = node.create_publisher(DriverStatus, topics.DRIVER_STATUS, STREAM)
        self.registration_pub = node.create_publisher(Registration, topics.TRACKER_REGISTRATION,
                                                      LATCHED)
        node.create_subscription(NeedleCommand, topics.NEEDLE_COMMAND,
                                 lambda m: self.commands.append(
                                     (time.time(), m.u1, m.u2, stamp_to_sec(m.header.stamp))),
                                 STREAM)
        node.create_subscription(ControllerStatus, topics.CONTROLLER_STATUS,
                                 lambda m: self.statuses.append((time.time(), m)), STREAM)
        self.client = ActionClient(node, Steer, topics.STEER_ACTION)
        self.plant = Plant(self, curvature=plant_curvature)
        self.driver = FakeDriver(self)
        try:
            for pub in (self.tip_pub, self.target_pub, self.joint_pub, self.driver_pub):
                wait_for(lambda: pub.get_subscription_count() > 0, 20,
                         what=f'controller subscription to {pub.topic_name}')
            wait_for(lambda: len(self.commands) > 5 and len(self.statuses) > 5, 20,
                     what='controller commands and status')
            assert self.client.wait_for_server(timeout_sec=20), 'action server not available'
        except Exception:
            self.close()
            raise

    def register(self, wait=True):
        """
        Publish a Registration taken now at the plant's joints, as the tracker does.

        With ``wait``, until the controller has it.
        """
        received = self.log_text().count('registration of')
        msg = Registration(child_frame_id=topics.BASE_FRAME, samples=20,
                           insertion_joint=self.plant.depth, rotation_joint=self.plant.theta)
        msg.header.stamp, msg.header.frame_id = sec_to_stamp(time.time()), 'aurora'
        msg.transform.rotation.w = 1.0
        self.registration_pub.publish(msg)
        if wait:
            wait_for(lambda: self.log_text().count('registration of') > received, 5,
                     what='the registration in the controller log')

    def latest_command(self):
        return (self.commands[-1][1], self.commands[-1][2]) if self.commands else (0.0, 0.0)

    def status(self):
        return self.statuses[-1][1]

    def wait_status(self, predicate, timeout=5.0, what='status'):
        wait_for(lambda: self.statuses and predicate(self.status()), timeout, what=what)
        return self.status()

    def send(self, mode=Steer.Goal.MODE_POINT, target=None, trajectory=(), tolerance=0.0,
             depth=0.0):
        goal = Steer.Goal(mode=mode, tolerance=tolerance, max_insertion_depth=depth)
        if target is not None:
            goal.target.x, goal.target.y, goal.target.z = (float(v) for v in target)
        goal.trajectory = list(trajectory)
        future = self.client.send_goal_async(
            goal, feedback_callback=lambda f: self.feedback.append((time.time(), f.feedback)))
        wait_for(future.done, 10, what='goal response')
        handle = future.result()
        assert handle.accepted
        return handle

    def result(self, handle, timeout=20.0):
        future = handle.get_result_async()
        wait_for(future.done, timeout, what='goal result')
        return future.result()

    def commands_between(self, t0, t1=math.inf):
        return [c for c in list(self.commands) if t0 <= c[0] <= t1]

    def close(self):
        self.plant.close()
        self.driver.close()
        code = self.proc.stop()
        return code

    def log_text(self):
        return self.log.read_text(errors='replace') if self.log.exists() else ''


@pytest.fixture
def controller(test_node, domain_id, tmp_path):
    """
    Return a factory that starts the node.

    ``controller(**params)``: the node has the config file's values, overridden by ``params``.
    """
    made = []

    def make(**params):
        h = Harness(test_node, domain_id, tmp_path, **params)
        made.append(h)
        return h
    yield make
    for h in made:
        code = h.close()
        print(h.log_text()[-3000:])
        assert code == 0, f'controller exited with {code}'


def nonzero(cmds):
    return [c for c in cmds if c[1] != 0.0 or c[2] != 0.0]


def test_table_i_target_reached_in_closed_loop(controller):
    h = controller(**FAST)
    h.plant.start()
    time.sleep(0.2)
    status = h.status()
    assert status.state == ControllerStatus.STATE_IDLE and 'WARNING' not in status.reason
    assert status.beta == pytest.approx(float(error_bound(0.02, 8 * math.pi, K)), rel=1e-9)
    t_send = time.time()
    handle = h.send(target=TABLE_I_TARGET)
    h.wait_status(lambda s: s.state == ControllerStatus.STATE_STEERING, what='STEERING')
    res = h.result(handle)
    r, true_error = res.result, h.plant.error(TABLE_I_TARGET)
    print(f'\nTable I target {np.array(TABLE_I_TARGET) * 1e3} mm: {r.reason}; final error '
          f'{r.final_error_norm * 1e3:.3f} mm (true {np.linalg.norm(true_error) * 1e3:.3f} mm), '
          f'depth {r.insertion_depth * 1e3:.1f} mm in {r.duration:.2f} s, {len(h.feedback)} '
          'feedback')
    assert res.status == GoalStatus.STATUS_SUCCEEDED
    assert r.reason_code == R.REASON_PASSED_TARGET and 'e_z <= 0' in r.reason
    assert r.final_error_norm < 0.3e-3 and np.linalg.norm(true_error) < 0.3e-3
    assert r.final_error.z <= 0 and r.insertion_depth == pytest.approx(h.plant.depth, abs=1e-9)
    assert 0.09 < r.insertion_depth < 0.095           # the ideal path is 90.8 mm long
    assert 8 <= len(h.feedback) / r.duration <= 12      # ~10 Hz
    steering = nonzero(h.commands_between(t_send))
    assert steering and max(abs(c[1]) for c in steering) == pytest.approx(0.02)
    # tip state -> command: computed (command stamp) and received back in the test process
    stamps = np.array([c[3] for c in steering])
    received = np.array([c[0] for c in steering])
    sent = np.array([t for t, _ in h.plant.sent if t_send < t < stamps[-1]])
    first = np.searchsorted(stamps, sent)
    ok = first < len(stamps)
    computed, round_trip = ((stamps[first[ok]] - sent[ok]) * 1e3,
                            (received[first[ok]] - sent[ok]) * 1e3)
    print(f'tip state -> command over {ok.sum()} states: computed p50 {np.median(computed):.2f} '
          f'ms, p99 {np.percentile(computed, 99):.2f} ms; received back p50 '
          f'{np.median(round_trip):.2f} ms, p99 {np.percentile(round_trip, 99):.2f} ms')
    assert np.median(computed) < 5.0
    done = h.wait_status(lambda s: s.state == ControllerStatus.STATE_DONE, what='DONE')
    assert 'e_z <= 0' in done.reason
    t_done = time.time()
    time.sleep(0.3)
    after = h.commands_between(t_done)
    # zero commands at the timer rate afterwards
    assert len(after) >= 20 and not nonzero(after)


def test_law_21_keeps_the_rotation_within_theta_max_and_reaches_the_target(controller):
    """
    Law (21) through the node: abs(theta) at most theta_max plus one period's turn.

    The same goal under law (19) turns the needle 590 deg.
    """
    theta_max = math.radians(180)
    h = controller(law='rotation_limited', theta_max=theta_max, alpha=math.radians(45), **FAST)
    h.plant.start()
    time.sleep(0.2)
    handle = h.send(target=TABLE_I_TARGET)
    st = h.wait_status(lambda s: s.state == ControllerStatus.STATE_STEERING, what='STEERING')
    assert st.law == 'rotation_limited'
    res = h.result(handle)
    r, true_error = res.result, np.linalg.norm(h.plant.error(TABLE_I_TARGET))
    print(f'\nlaw (21), theta_max 180 deg: {r.reason}; true final error '
          f'{true_error * 1e3:.3f} mm, '
          f'peak abs(theta) {math.degrees(h.plant.theta_peak):.1f} deg')
    assert res.status == GoalStatus.STATUS_SUCCEEDED, r.reason
    assert true_error < 1e-3
    assert h.plant.theta_peak <= theta_max + FAST['lambda2'] * PERIOD
    assert h.plant.theta_peak > theta_max / 2, 'the goal needed no rotation: no test of (21)'


REFUSALS = [
    ('inside the torus', [0.0, -0.005, 0.002], {}, ['inside the torus', '[ 0., -5.,  2.] mm']),
    ('carried inside the torus by the alignment turn', [0.0025, 0.0144, 0.06], {},
     ['alignment turn of 163 deg (0.45 s, 2.3 mm of insertion)', 'inside the torus']),
    ('behind the tip', [0.0, 0.01, -0.01], {}, ['not in front of the tip', 'e_z = -10.000 mm']),
    ('NaN target', [math.nan, 0.0, 0.05], {}, ['not finite', 'nan']),
    ('past the depth limit', [0.0, 0.0, 0.12], {'depth': 0.1},
     ['depth limit 100.0 mm', '120.0 mm']),
    ('goal depth above the node limit', TABLE_I_TARGET, {'depth': 0.2},
     ['max_insertion_depth', '0.2']),
    ('bad trajectory', None, {'mode': Steer.Goal.MODE_TRAJECTORY,
                              'trajectory': [TrajectoryPoint(), TrajectoryPoint()]},
     ['not strictly increasing']),
]


def test_unreachable_goals_are_refused_and_nothing_moves(controller):
    h = controller()
    t_start = time.time()
    # no tip state at all yet
    res = h.result(h.send(target=TABLE_I_TARGET))
    assert res.status == GoalStatus.STATUS_ABORTED and res.result.reason_code == R.REASON_NOT_READY
    assert 'no valid fresh tip state' in res.result.reason, res.result.reason
    # fixed states: the plant only moves if a non-zero command comes
    h.plant.start()
    time.sleep(0.2)
    for name, target, kw, words in REFUSALS:
        res = h.result(h.send(target=target, **kw))
        reason = res.result.reason
        print(f'\n{name}: {reason}')
        assert res.status == GoalStatus.STATUS_ABORTED, name
        assert res.result.reason_code == R.REASON_REFUSED, (name, reason)
        assert reason.startswith('refused: ') and all(w in reason for w in words), (name, reason)
        st = h.wait_status(lambda s: s.reason == reason, what=f'status of {name}')
        assert st.state == ControllerStatus.STATE_REFUSED
    time.sleep(0.2)
    cmds = h.commands_between(t_start)
    assert not nonzero(cmds), nonzero(cmds)[:5]
    elapsed = time.time() - t_start
    # ~ timer rate
    assert len(cmds) >= 0.5 * 100 * elapsed, f'{len(cmds)} commands in {elapsed:.2f} s'
    assert h.plant.depth == 0.0 and h.plant.theta == 0.0


def steering(controller, steer_for, **params):
    """
    Steer a controller's running plant to TABLE_I_TARGET for ``steer_for`` s.

    The controller has FAST gains and ``params``; returns (harness, goal handle).
    """
    h = controller(**dict(FAST, **params))
    h.plant.start()
    time.sleep(0.2)
    handle = h.send(target=TABLE_I_TARGET)
    h.wait_status(lambda s: s.state == ControllerStatus.STATE_STEERING, what='STEERING')
    time.sleep(steer_for)
    return h, handle


def test_stale_state_holds_within_one_period_and_resumes(controller):
    h, handle = steering(controller, 1.0)
    t_last = h.plant.pause()
    time.sleep(STATE_TIMEOUT + 0.4)
    st = h.status()
    assert st.state == ControllerStatus.STATE_HOLDING and 'stale' in st.reason, st.reason
    deadline = t_last + STATE_TIMEOUT
    before = h.commands_between(t_last, deadline - 0.002)
    assert before and len(nonzero(before)) == len(before)  # the held command until the timeout
    zeros = [c for c in h.commands_between(t_last) if c[1] == 0.0 and c[2] == 0.0]
    delay, received = zeros[0][3] - deadline, zeros[0][0] - deadline
    print(f'\nstale -> zero command: computed {delay * 1e3:.1f} ms, received {received * 1e3:.1f} '
          f'ms after the state timeout expired (timer period {PERIOD * 1e3:.0f} ms)')
    assert 0.0 <= delay <= PERIOD + SLACK
    assert not nonzero(h.commands_between(zeros[0][0]))
    t_resume = time.time()
    h.plant.start()
    h.wait_status(lambda s: s.state == ControllerStatus.STATE_STEERING, what='STEERING again')
    assert nonzero(h.commands_between(t_resume))
    res = h.result(handle)
    assert res.result.reason_code == R.REASON_PASSED_TARGET, res.result.reason
    assert res.result.final_error_norm < 0.3e-3


def test_nan_and_invalid_states_command_zero_and_abort_after_hold_timeout(controller):
    h, handle = steering(controller, 0.5, hold_timeout=1.0)
    h.plant.corrupt = 'nan'
    wait_for(lambda: h.plant.sent[-1][1] == 'nan', 1, what='NaN state sent')
    t_nan = next(t for t, c in h.plant.sent if c == 'nan')
    st = h.wait_status(lambda s: s.state == ControllerStatus.STATE_HOLDING, what='HOLDING')
    assert 'not finite' in st.reason, st.reason
    zero = next(c for c in h.commands_between(t_nan) if c[1] == 0.0 and c[2] == 0.0)
    print(f'\nNaN state -> zero command computed in {(zero[3] - t_nan) * 1e3:.1f} ms, '
          f'received in {(zero[0] - t_nan) * 1e3:.1f} ms')
    # the node zeroes on the NaN state itself (a few ms; the figure includes the test's own publish
    # delay, tens of ms on a loaded machine), well before the state could go stale
    assert zero[3] - t_nan < STATE_TIMEOUT
    time.sleep(0.3)
    h.plant.corrupt = 'invalid'
    st = h.wait_status(lambda s: 'valid == false' in s.reason, what='invalid reason')
    assert st.state == ControllerStatus.STATE_HOLDING
    res = h.result(handle, timeout=5)
    t_end = time.time()
    assert res.status == GoalStatus.STATUS_ABORTED and res.result.reason_code == R.REASON_ABORTED
    assert 'hold_timeout' in res.result.reason, res.result.reason
    # the hold began with the first zero command after the last moving one: on the NaN state, or
    # earlier when this test's own publishing stalled past the state timeout before it (seen once:
    # "holding: tip state stale" 0.2 s before the NaN, abort 0.82 s after it, held 1.00 s)
    cmds = h.commands_between(0.0)
    last_moving = max(c[3] for c in nonzero(cmds))
    hold_start = min(c[3] for c in cmds if c[3] > last_moving)
    assert 0.95 < t_end - hold_start < 1.3
    assert not nonzero(h.commands_between(zero[0]))


def test_preempt_and_cancel_command_zero(controller):
    h, first = steering(controller, 0.5)
    deeper = [0.02, -0.02, 0.1]
    assert check_target(h.plant.error(deeper), K).ok
    second = h.send(target=deeper)
    res = h.result(first, timeout=5)
    assert res.status == GoalStatus.STATUS_ABORTED and res.result.reason_code == R.REASON_CANCELED
    assert 'preempted' in res.result.reason
    time.sleep(0.5)
    t_cancel = time.time()
    assert nonzero(h.commands_between(t_cancel - 0.2, t_cancel))        # the second goal steers
    future = second.cancel_goal_async()
    wait_for(future.done, 5, what='cancel response')
    assert len(future.result().goals_canceling) == 1
    t_ack = time.time()
    res = h.result(second, timeout=5)
    assert res.status == GoalStatus.STATUS_CANCELED and res.result.reason_code == R.REASON_CANCELED
    assert res.result.final_error_norm > 0.005 and math.isfinite(res.result.final_error_norm)
    st = h.wait_status(lambda s: s.state == ControllerStatus.STATE_DONE, what='DONE')
    assert 'canceled' in st.reason
    time.sleep(0.3)
    after = h.commands_between(t_ack + 0.05)
    assert len(after) >= 20 and not nonzero(after)
    zero = next(c for c in h.commands_between(t_cancel) if c[1] == 0.0 and c[2] == 0.0)
    print(f'\ncancel: zero command computed {(zero[3] - t_cancel) * 1e3:.1f} ms after the request '
          f'was sent, cancel acknowledged after {(t_ack - t_cancel) * 1e3:.1f} ms')


def test_bound_warning_in_log_and_status(controller):
    h = controller(lambda2=0.03)         # lambda2/lambda1 = 6 rad/m <= k = 7.8125 1/m
    st = h.wait_status(lambda s: 'WARNING' in s.reason, what='warning in status')
    assert 'lambda2/lambda1 = 6 rad/m <= k = 7.812' in st.reason and math.isnan(st.beta)
    wait_for(lambda: 'lambda2/lambda1 = 6 rad/m' in h.log_text(), 5, what='warning in the log')
    assert 'WARN' in h.log_text()


def test_moving_target_and_trajectory(controller):
    h = controller(**FAST)
    h.plant.start()
    time.sleep(0.2)
    # Sec. IX-D: the target moves while inserting
    handle = h.send(mode=Steer.Goal.MODE_MOVING_POINT, target=[0.0, -0.02, 0.085])
    time.sleep(0.5)
    moved = [0.02, -0.02, 0.085]
    msg = PointStamped()
    msg.header.frame_id = topics.BASE_FRAME
    msg.point.x, msg.point.y, msg.point.z = moved
    for _ in range(3):
        h.target_pub.publish(msg)
        time.sleep(0.05)
    res = h.result(handle)
    print(f'\nmoving target: {res.result.reason}, '
          f'error {res.result.final_error_norm * 1e3:.3f} mm')
    assert res.result.reason_code == R.REASON_PASSED_TARGET
    assert res.result.final_error_norm < 0.3e-3 and np.linalg.norm(h.plant.error(moved)) < 0.3e-3
    # law (22) along the phantom trajectory (24) for 2 s, from the current tip pose
    r0, p0, t = h.plant.r.copy(), h.plant.p.copy(), np.arange(0, 2.01, 0.1)
    a, b, w = 0.3e-3, 3e-3, 0.05
    local = np.c_[a * t * np.sin(w * t), a * t * (np.cos(w * t) - 1), b * t]
    velocity = np.c_[a * (np.sin(w * t) + w * t * np.cos(w * t)),
                     a * (np.cos(w * t) - 1 - w * t * np.sin(w * t)), np.full_like(t, b)]
    points = [TrajectoryPoint(position=point(p0 + r0 @ q), velocity=vector3(r0 @ v))
              for q, v in zip(local, velocity)]
    for sample, ti in zip(points, t):
        sample.time_from_start.sec, sample.time_from_start.nanosec = (int(ti),
                                                                      int(round((ti % 1) * 1e9)))
    h.plant.real_time = True
    handle = h.send(mode=Steer.Goal.MODE_TRAJECTORY, trajectory=points)
    st = h.wait_status(lambda s: s.state == ControllerStatus.STATE_STEERING, what='tracking')
    assert st.law == 'trajectory'
    res = h.result(handle)
    r = res.result
    print(f'trajectory (24) for 2 s: {r.reason}, final error {r.final_error_norm * 1e3:.3f} mm, '
          f'depth {r.insertion_depth * 1e3:.2f} mm, {r.duration:.2f} s')
    assert res.status == GoalStatus.STATUS_SUCCEEDED and r.reason_code == R.REASON_TRAJECTORY_END
    assert 2.0 <= r.duration < 2.2 and r.final_error_norm < 0.5e-3
    assert r.insertion_depth == pytest.approx(0.006, abs=0.0015)


def test_passing_the_target_far_off_ends_missed_not_succeeded(controller):
    """
    e_z <= 0 alone is no success.

    A needle that curves less than the controller expects passes the target millimetres off.
    """
    h = controller(plant_curvature=3.0, **FAST)
    h.plant.start()
    time.sleep(0.2)
    res = h.result(h.send(target=TABLE_I_TARGET))
    r = res.result
    print(f'\n{r.reason}')
    assert res.status == GoalStatus.STATUS_ABORTED and r.reason_code == R.REASON_MISSED, r.reason
    assert r.final_error_norm > 1e-3 and np.linalg.norm(h.plant.error(TABLE_I_TARGET)) > 1e-3
    assert 'missed: e_z <= 0' in r.reason and '1.000 mm' in r.reason


def test_driver_reporting_motion_disabled_ends_the_goal_at_once(controller):
    h, handle = steering(controller, 0.5)
    t_off = time.time()
    h.driver.enabled = False
    res = h.result(handle, timeout=5)
    t_end = time.time()
    print(f'\n{res.result.reason}: {(t_end - t_off) * 1e3:.0f} ms after the driver said so')
    assert (res.status == GoalStatus.STATUS_ABORTED
            and res.result.reason_code == R.REASON_DRIVER_LOST)
    assert 'motion disabled (insertion: FAULT)' in res.result.reason
    assert t_end - t_off < 0.3                             # DriverStatus comes at 10 Hz
    # the driver recovered: the goal stays ended
    h.driver.enabled = True
    time.sleep(0.5)
    assert not nonzero(h.commands_between(t_end))


def test_a_driver_that_comes_and_goes_ends_the_goal_by_its_time_lost_in_all(controller):
    h, handle = steering(controller, 0.5, hold_timeout=1.0)
    t_first = time.time()
    result = handle.get_result_async()
    while not result.done() and time.time() - t_first < 6.0:
        h.driver.silent.set()                              # 0.8 s silent: stale after 0.5 s,
        time.sleep(0.8)                                    # counted from the last joint state
        h.driver.silent.clear()
        time.sleep(0.4)
    res = h.result(handle, timeout=5)
    took = time.time() - t_first
    print(f'\n{res.result.reason} ({took:.2f} s after the first silence)')
    assert (res.result.reason_code == R.REASON_DRIVER_LOST
            and 'in all >= hold_timeout' in res.result.reason)
    assert 1.2 < took < 3.0                                # 0.8 s lost in each 1.2 s cycle


def test_a_jump_of_the_tip_estimate_no_motion_explains_ends_the_goal(controller):
    h, handle = steering(controller, 0.5)
    h.plant.p = h.plant.p + [0.01, 0.0, 0.0]
    res = h.result(handle, timeout=5)
    print(f'\n{res.result.reason}')
    assert res.status == GoalStatus.STATUS_ABORTED
    assert (res.result.reason_code == R.REASON_ESTIMATE_UNRELIABLE
            and 'moved 10.' in res.result.reason)


def test_a_goal_is_not_started_while_the_drives_are_disabled(controller):
    h = controller()
    h.driver.enabled = False
    h.plant.start()
    time.sleep(0.3)
    t_send = time.time()
    res = h.result(h.send(target=TABLE_I_TARGET))
    assert res.result.reason_code == R.REASON_NOT_READY and 'drives not ready' in res.result.reason
    assert not nonzero(h.commands_between(t_send))


@pytest.mark.parametrize(
    'pause, code', [(False, R.REASON_PASSED_TARGET), (True, R.REASON_ESTIMATE_UNRELIABLE)],
    ids=['no hold', 'a hold'])
def test_a_hold_within_the_settle_time_makes_the_result_unreliable(controller, pause, code):
    """
    settle_time 4 s: a goal of 4.6 s or more succeeds.

    Held on invalid states 3 s into it, the 1.6 s (up to about 3 s on a loaded host, where the
    plant waits for each reply) left do not. (A state that is merely late does not unsettle: see
    the stale-state test.)
    """
    h, handle = steering(controller, 3.0, settle_time=4.0)
    if pause:
        h.plant.corrupt = 'invalid'                        # the estimator says: not valid
        time.sleep(0.2)
        h.plant.corrupt = None
    res = h.result(handle)
    print(f'\n{res.result.reason}')
    assert res.result.reason_code == code, res.result.reason
    if pause:
        assert 'settle_time 4 s' in res.result.reason and res.status == GoalStatus.STATUS_ABORTED


@pytest.mark.parametrize('params, words', [
    ({'alpha': 5.0}, ["'alpha'", "'theta_max'", 'alpha < theta_max']),
    ({'lambda2': 40.0}, ["'lambda2'", "'rate'", "'epsilon'", 'lambda2 / rate / epsilon < 2']),
])
def test_cross_parameter_rules_stop_the_node_with_exit_2(params, words, domain_id, tmp_path):
    values = yaml.safe_load((REPO / 'config' / 'needle_controller.yaml').read_text())
    values['needle_controller']['ros__parameters'].update(params)
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump(values))
    node = NodeProcess('needle_controller', 'controller_node', domain_id, params=path)
    code = node.proc.wait(30)
    out = node.output()
    assert code == 2 and all(w in out for w in words), out


# --- the registration a goal needs ---------------------------------------------------------------

def test_a_goal_needs_a_registration_taken_since_the_previous_goal(controller):
    h = controller(require_registration=True, **FAST)
    sub = next(i for i in h.node.get_subscriptions_info_by_topic(topics.TRACKER_REGISTRATION)
               if i.node_name == 'needle_controller')
    assert sub.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL   # a late joiner gets it
    h.plant.start()
    time.sleep(0.2)
    t0 = time.time()
    res = h.result(h.send(target=TABLE_I_TARGET))
    r = res.result
    print(f'\n{r.reason}')
    assert res.status == GoalStatus.STATUS_ABORTED and r.reason_code == R.REASON_NOT_REGISTERED
    assert r.reason.startswith('refused: not registered: no registration')
    assert topics.TRACKER_REGISTER in r.reason
    st = h.wait_status(lambda s: s.reason == r.reason, what='refusal')
    assert st.state == ControllerStatus.STATE_REFUSED
    assert not nonzero(h.commands_between(t0)) and h.plant.depth == 0.0
    h.register()
    res = h.result(h.send(target=TABLE_I_TARGET))
    assert res.status == GoalStatus.STATUS_SUCCEEDED, res.result.reason
    # the needle moved: the next goal needs a registration taken since
    ahead = h.plant.p + h.plant.r @ np.array([0.0, -0.005, 0.05])
    assert check_target(h.plant.error(ahead), K).ok
    t1, depth1 = time.time(), h.plant.depth
    res = h.result(h.send(target=ahead))
    r = res.result
    print(r.reason)
    assert r.reason_code == R.REASON_NOT_REGISTERED, r.reason
    assert 'the needle moved since' in r.reason
    time.sleep(0.2)
    assert not nonzero(h.commands_between(t1)) and h.plant.depth == depth1
    h.register()
    handle = h.send(target=ahead)
    h.wait_status(lambda s: s.state == ControllerStatus.STATE_STEERING, what='STEERING')
    wait_for(handle.cancel_goal_async().done, 5, what='cancel response')
    assert h.result(handle).result.reason_code == R.REASON_CANCELED


# --- one commander at a time ---------------------------------------------------------------------

def test_while_another_node_publishes_commands_the_idle_controller_stands_aside(
        controller, test_node):
    h = controller()
    h.plant.start()
    time.sleep(0.2)
    other = test_node.node.create_publisher(NeedleCommand, topics.NEEDLE_COMMAND, STREAM)
    wait_for(lambda: time.time() - h.commands[-1][0] > 0.2, 10, what='the controller silent')
    res = h.result(h.send(target=TABLE_I_TARGET))
    print(f'\n{res.result.reason}')
    assert res.result.reason_code == R.REASON_NOT_READY
    assert f'another node publishes on {topics.NEEDLE_COMMAND} (test_probe)' in res.result.reason
    test_node.node.destroy_publisher(other)
    t_gone = time.time()
    wait_for(lambda: len(h.commands_between(t_gone)) > 20, 10, what='zero commands again')
    assert not nonzero(h.commands_between(t_gone)) and h.plant.depth == 0.0


# --- the rig tools as processes against it -------------------------------------------------------

def tool(name, domain_id, *args):
    """Run the installed needle_experiments tool ``name`` with ``args``, its output captured."""
    return subprocess.Popen(command('needle_experiments', name, args=[str(a) for a in args]),
                            env=ros_env(domain_id), stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def tracker_services(h):
    """
    Serve the tracker's ~/register and the estimator's ~/reset from the test node.

    ~/register: the tip frame becomes needle_base; a Registration is published. Returns the
    list of their calls.
    """
    calls = []

    def register(_request, response):
        h.plant.r, h.plant.p = np.eye(3), np.zeros(3)
        h.register(wait=False)
        calls.append(('register', time.time()))
        response.success, response.message = True, 'registered at the tip'
        return response

    def reset(_request, response):
        calls.append(('reset', time.time()))
        response.success = True
        return response
    h.node.create_service(Trigger, topics.TRACKER_REGISTER, register)
    h.node.create_service(Trigger, topics.ESTIMATOR_RESET, reset)
    return calls


def test_send_goal_prints_progress_and_the_result_and_exits_0_on_success(controller, domain_id):
    h = controller(require_registration=True, **FAST)
    calls = tracker_services(h)
    h.plant.start()
    proc = tool('send_goal', *[domain_id, *TABLE_I_TARGET], '--register', '--rate', 4,
                '--domain', domain_id)
    out, err = proc.communicate(timeout=90)
    print(out, err)
    assert proc.returncode == 0, err
    assert [c[0] for c in calls] == ['register', 'reset'] and 'registered at the tip' in out
    progress = [line for line in out.splitlines() if ' s  depth ' in line]
    assert len(progress) >= 2 and all(' mm  error ' in p and p.endswith(' deg') for p in progress)
    assert 'succeeded: PASSED_TARGET: e_z <= 0' in out
    final = float(re.search(r'final error ([0-9.]+) mm', out).group(1))
    depth = float(re.search(r'insertion depth ([0-9.]+) mm', out).group(1))
    assert final < 0.3 and depth == pytest.approx(h.plant.depth * 1e3, abs=0.5)


def test_ctrl_c_of_send_goal_cancels_the_goal_and_waits_for_the_confirmation(
        controller, domain_id):
    h = controller(**FAST)
    h.plant.start()
    proc = tool('send_goal', *[domain_id, *TABLE_I_TARGET], '--domain', domain_id)
    h.wait_status(lambda s: s.state == ControllerStatus.STATE_STEERING, 30, what='STEERING')
    time.sleep(0.3)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=30)
    t_exit = time.time()
    print(out, err)
    assert proc.returncode == 1
    assert 'the controller confirmed the cancel' in err
    assert 'canceled: CANCELED: canceled by the client' in out
    st = h.wait_status(lambda s: s.state == ControllerStatus.STATE_DONE, what='DONE')
    assert 'canceled by the client' in st.reason
    time.sleep(0.2)
    assert h.commands_between(t_exit) and not nonzero(h.commands_between(t_exit))


def test_send_goal_exits_2_on_bad_arguments_and_3_without_an_action_server(domain_id, tmp_path):
    runs = {'two coordinates': (['0.01', '0.02'], 2, 'three coordinates X Y Z'),
            'no such file': (['--file', tmp_path / 'none.csv'], 2, 'No such file'),
            'no server': (['0', '0', '0.05', '--wait', 1, '--domain', domain_id], 3,
                          f'no action server {topics.STEER_ACTION} within 1 s')}
    procs = {name: tool('send_goal', domain_id, *args) for name, (args, _, _) in runs.items()}
    for name, (_, code, words) in runs.items():
        _, err = procs[name].communicate(timeout=60)
        assert procs[name].returncode == code and words in err, (name, err)


def retracting(controller, depth, registered_at=None):
    """
    Return a controller beside a plant whose needle is ``depth`` [m] in (straight).

    Registered at ``registered_at`` [m] if given.
    """
    h = controller()
    if registered_at is not None:
        h.plant.depth = registered_at
        h.register()
    h.plant.depth, h.plant.p = depth, np.array([0.0, 0.0, depth])
    h.plant.real_time = True
    h.plant.start()
    return h


def test_retract_backs_out_to_the_registration_depth_while_the_controller_stands_aside(
        controller, domain_id):
    h = retracting(controller, 0.03, registered_at=0.02)
    t0 = time.time()
    proc = tool('retract', domain_id, '--speed', 0.005)
    out, err = proc.communicate(timeout=60)
    t_exit = time.time()
    print(out, err)
    assert proc.returncode == 0, err
    assert 'from 30.0 mm to 20.0 mm (the latest registration)' in out and 'done' in out
    assert h.plant.depth == pytest.approx(0.02, abs=0.3e-3)
    moving = nonzero(h.commands_between(t0, t_exit))
    assert len(moving) > 50 and all(c[1] == -0.005 and c[2] == 0.0 for c in moving)
    # no zero command of the controller's in between
    assert len(h.commands_between(moving[0][0], moving[-1][0])) == len(moving)
    wait_for(lambda: len(h.commands_between(t_exit)) > 20, 10, what='the controller again')
    assert not nonzero(h.commands_between(t_exit))
    assert h.plant.depth == pytest.approx(0.02, abs=0.3e-3)


def test_retract_refuses_while_a_goal_is_active_and_moves_nothing(controller, domain_id):
    h, handle = steering(controller, 0.3)
    t0 = time.time()
    proc = tool('retract', domain_id, 0.0)
    out, err = proc.communicate(timeout=60)
    print(out, err)
    assert proc.returncode == 3 and 'refused: a Steer goal is active' in err
    assert not [c for c in h.commands_between(t0) if c[1] < 0.0]
    assert h.result(handle).result.reason_code == R.REASON_PASSED_TARGET     # the goal went on


def test_ctrl_c_of_retract_stops_the_needle_before_it_exits(controller, domain_id):
    h = retracting(controller, 0.03)
    proc = tool('retract', domain_id, 0.0, '--speed', 0.002)
    wait_for(lambda: h.plant.depth < 0.029, 30, what='1 mm of retraction')
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=30)
    t_exit = time.time()
    print(out, err)
    assert proc.returncode == 1 and 'interrupted: needle stopped at' in err
    assert h.commands_between(0.0)[-1][1:3] == (0.0, 0.0)
    depth = h.plant.depth
    time.sleep(0.5)
    assert h.plant.depth == depth and 0.02 < depth < 0.029
    assert not nonzero(h.commands_between(t_exit))


def test_the_runner_on_a_running_graph_prompts_registers_and_resets_before_each_goal(
        controller, domain_id, tmp_path):
    h = controller(require_registration=True, **FAST)
    calls = tracker_services(h)
    h.plant.start()
    goals = [{'target': [0.0, -0.005, 0.05]}, {'target': [0.005, 0.0, 0.05]},
             {'target': [0.0, 0.0, 0.05]}]
    exp = tmp_path / 'three_targets.yaml'
    exp.write_text(yaml.safe_dump({'name': 'three_targets', 'controller': {'lambda1': 0.005},
                                   'goals': goals}))
    proc = tool('run_experiment', domain_id, exp, '--running-graph', '--domain', domain_id,
                '--out', tmp_path / 'out')
    out, err = proc.communicate(input='\n\n', timeout=300)   # the operator goes twice, then leaves
    print(out, err)
    assert proc.returncode == 1 and 'stdin closed; 2 of 3 trial(s) run' in out
    assert "the experiment's controller settings are not" in out
    for n, target in ((1, '[0 -5 50]'), (2, '[5 0 50]'), (3, '[0 0 50]')):
        assert f'Trial {n} of 3: target {target} mm in needle_base.\n  Reposition the' in out
    assert [c[0] for c in calls] == ['register', 'reset'] * 2
    active = (ControllerStatus.STATE_STEERING, ControllerStatus.STATE_HOLDING)
    steering = [t for (t, s), (_, before) in zip(h.statuses[1:], h.statuses)    # goal starts
                if s.state == ControllerStatus.STATE_STEERING and before.state not in active]
    assert len(steering) == 2
    assert calls[1][1] < steering[0] < calls[2][1] < calls[3][1] < steering[1]
    for n in (1, 2):
        rec = yaml.safe_load((tmp_path / 'out' / f'trial_{n:02d}' / 'trial.yaml').read_text())
        assert rec['result']['reason_code'] == R.REASON_PASSED_TARGET and rec['metrics'] is None
        assert f'trial {n}: sensed final error ' in out
        assert (tmp_path / 'out' / f'trial_{n:02d}' / 'bag' / 'metadata.yaml').is_file()
    assert not (tmp_path / 'out' / 'report.md').exists()
