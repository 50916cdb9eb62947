"""
ROS node of the sliding-mode controller: tip state in, needle command out, Steer action.

Data flow (docs/architecture.md):

- ``/estimator/tip_state`` (TipState, STREAM QoS): on every state of an active
  goal the node forms the error (2), runs :class:`Controller.update` with the
  measured depth and theta, and publishes ``/needle/command`` at once (the
  latency path: no timer in between).
- A timer at ``rate`` publishes ``/controller/status``; it commands zero when
  there is no active goal (and no other node commands, below) or the tip state
  is stale (by its header stamp against the node clock), and re-sends the held
  command when fresh states come slower than ``rate``, so commands flow at
  least at ``rate``. Feedback of the
  active goal goes out at about 10 Hz, ``/diagnostics`` at 1 Hz.
- ``/controller/steer`` (action Steer): one goal at a time; a new goal
  preempts the active one (which ends ABORTED with REASON_CANCELED, "preempted").
  Goals are always accepted and then refused (aborted, REASON_REFUSED, with the
  reason) when the target is unreachable (6) (at the start, or after the
  alignment turn the law starts with), not finite, behind the tip or past the
  depth limit, when there is no valid fresh tip state (NOT_READY), or
  without a registration (NOT_REGISTERED, below): the client gets the reason
  and nothing moves.
- ``/controller/target`` (PointStamped): new target of a MODE_MOVING_POINT goal.
- ``/controller/goal_target`` (PointStamped, needle_base, transient local): the
  target of the latest point goal, accepted or refused (a refused one is worth
  seeing too), and each new target of a moving-point goal; for viewers
  (``needle_visualization``), never read back.
- ``/robot/driver_status`` (DriverStatus) and ``/joint_states``: whether
  the drives follow the commands (driver_watch.py).
- ``/tracker/registration`` (Registration, transient local): with
  ``require_registration`` a goal is refused NOT_REGISTERED before any motion
  unless the latest registration was taken after the previous goal ended
  (registration.py).
- Another node publishing on ``/needle/command`` (the ``retract`` tool) has
  the needle: while it does, the idle controller sends no zero commands (they
  would interleave with its commands) and refuses goals NOT_READY.

A goal whose tip state is stale, not finite or invalid holds (zero command,
STATE_HOLDING) and resumes with the next fresh state; it aborts after
``hold_timeout`` of continuous holding. It holds too while the driver's status
or joint states are stale, and ends DRIVER_LOST once that has lasted
``hold_timeout`` summed over the goal, or at once when the driver reports
motion disabled (so a later ``~/recover`` of the driver moves nothing). A tip
estimate that jumps further than the insertion explains ends the goal
ESTIMATE_UNRELIABLE. Goals are refused NOT_READY while there is no valid fresh
tip state, the drives do not follow commands, the command publisher has not
matched every subscriber of its topic yet, or another node publishes on it.

Goal outcomes: PASSED_TARGET (within the goal's tolerance, else the
``success_tolerance`` or the bound (14) if larger: otherwise MISSED),
WITHIN_TOLERANCE and TRAJECTORY_END succeed if the tip states were valid
without a hold over ``settle_time`` before the end (otherwise
ESTIMATE_UNRELIABLE); DEPTH_LIMIT, REFUSED, NOT_READY, NOT_REGISTERED, ABORTED,
DRIVER_LOST and preemption abort; a client's cancel ends CANCELED.

Executors: the node's callbacks (tip state, target, timer) run on the
EventsExecutor (``needle_common.node_main``: the least CPU per callback). The
Steer action lives on a second node, ``needle_controller_goals``, spun by a
SingleThreadedExecutor in a thread of its own: its execute callback is a
coroutine awaiting its goal's end (an rclpy Future, set when the goal ends),
which the EventsExecutor would re-run without pause (a core busy) and
the single-threaded one resumes only when woken. The lock serialises the two
threads; no callback blocks on anything but it.
"""
import math
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped
from needle_common import topics
from needle_common.conversions import frame, point, stamp_to_sec, vector3, xyz
from needle_common.node_main import EVENTS, main_for
from needle_common.qos import COMMAND, LATCHED, STREAM
from needle_common.ros_params import declare
from needle_model.unicycle import tip_error
from needle_steering_msgs.action import Steer
from needle_steering_msgs.msg import (
    ControllerStatus, DriverStatus, NeedleCommand, Registration, TipState)
import numpy as np
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.task import Future
from sensor_msgs.msg import JointState

from .controller import Controller
from .driver_watch import DriverWatch, LossTimer
from .error_bound import error_bound
from .laws import RotationLimitedLaw, SlidingModeLaw, TrackingLaw
from .parameters import bound_warning, check_rules, SPEC
from .reachability import check_target
from .registration import RegistrationWatch
from .sliding_surface import sigma
from .termination import Stop, StopCriteria
from .trajectory import Trajectory

NODE_NAME = 'needle_controller'
R = Steer.Result
STOP_TO_RESULT = {
    Stop.REACHED: (R.REASON_WITHIN_TOLERANCE, '||e|| within tolerance {tolerance:.3f} mm'),
    Stop.PASSED: (R.REASON_PASSED_TARGET, 'e_z <= 0: error stopped decreasing'),
    Stop.DEPTH_LIMIT: (R.REASON_DEPTH_LIMIT, 'insertion depth limit {depth_limit:.1f} mm reached'),
    Stop.INVALID_ERROR: (R.REASON_ABORTED, 'aborted: error not finite'),
}
SUCCEEDED = (R.REASON_PASSED_TARGET, R.REASON_WITHIN_TOLERANCE, R.REASON_TRAJECTORY_END)
REFUSED = (R.REASON_REFUSED, R.REASON_NOT_READY, R.REASON_NOT_REGISTERED)   # before any motion
FEEDBACK_PERIOD = 0.1       # [s]
JUMP_SIGMAS = 5.0           # position standard deviations of the estimate a jump may add
DIAGNOSTICS_PERIOD = 1.0    # [s]


def _mm(v):
    return '[' + ', '.join(f'{x * 1e3:.3f}' for x in np.asarray(v, dtype=float)) + '] mm'


class _Tip:
    """One received tip state, parsed; ``problem`` says why it is not usable (None = usable)."""

    __slots__ = ('stamp', 'r', 'p', 'depth', 'theta', 'curvature', 'position_sigma', 'problem')

    def __init__(self, msg):
        self.stamp = stamp_to_sec(msg.header.stamp)
        q = msg.pose.orientation
        qn = math.sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w)
        self.depth, self.theta, self.curvature = msg.insertion_depth, msg.theta, msg.curvature
        c = msg.covariance
        spread = c[0] + c[7] + c[14]                   # trace of the position block [m^2]
        self.position_sigma = math.sqrt(spread) if math.isfinite(spread) and spread > 0 else 0.0
        self.problem = None
        if not msg.valid:
            self.problem = 'tip state invalid (valid == false)'
        elif msg.header.frame_id not in ('', topics.BASE_FRAME):
            self.problem = f"tip state in frame '{msg.header.frame_id}', not '{topics.BASE_FRAME}'"
        elif not (math.isfinite(qn) and qn > 1e-6):
            self.problem = 'tip state orientation not finite or zero'
        if self.problem is None:
            self.r, self.p = frame(msg.pose)
            if not (np.isfinite(self.r).all() and np.isfinite(self.p).all()
                    and math.isfinite(self.depth) and math.isfinite(self.theta)):
                self.problem = 'tip state not finite (NaN or inf)'
        else:
            self.r = self.p = None


class _Goal:
    """The controller's record of one Steer goal."""

    def __init__(self, handle, t0):
        self.handle = handle
        self.id = bytes(handle.goal_id.uuid).hex()[:8]
        self.mode = handle.request.mode
        self.t0 = t0                    # node clock at acceptance [s]; trajectory time 0
        self.t_end = None
        self.law_name = ''
        self.controller = None
        self.target = None              # p_d of point goals [m]
        self.trajectory = None
        self.depth0 = self.theta0 = 0.0
        self.radius = math.nan          # ||e|| [m] within which stopping at e_z <= 0 succeeds
        self.e = np.full(3, np.nan)     # last error (2) from an estimated state [m]
        # (stamp [s], p [m], insertion joint [m]) of the last state steered on
        self.previous = None
        self.settled_since = t0         # node time since states were usable without a hold [s]
        self.driver_lost = LossTimer()  # time the drives did not follow commands, summed [s]
        self.holding_since = None       # node time the current hold began [s]
        self.hold_reason = ''
        self.last_feedback = -math.inf
        self.code = None                # result reason code once ended
        self.reason = ''
        self.by_client = False          # ended by the client's cancel request
        # result set when the goal ends; its execute callback awaits it
        self.ended = Future()
        self.returned = False           # the execute callback has returned the result

    @property
    def active(self):
        return not self.ended.done()


class ControllerNode(Node):
    """The sliding-mode steering controller (Rucker et al. 2013), laws (5), (19), (21), (22)."""

    def __init__(self):
        super().__init__(NODE_NAME)
        self.params = p = declare(self, SPEC)
        check_rules(p)
        self._law_name = p['law']
        base = SlidingModeLaw(p['lambda1'], p['lambda2'],
                              0.0 if p['law'] == 'sign' else p['epsilon'])
        self._point_law = (RotationLimitedLaw(base, p['theta_max'], p['alpha'])
                           if p['law'] == 'rotation_limited' else base)
        # the alignment turn a point goal starts with, predicted by the refusal: law (21)
        # turns as its base law while abs(theta) <= theta_max
        self._turn_law = base
        self._tracking_law = TrackingLaw(p['lambda1'], p['lambda2'], p['k_p'], p['u1_max'],
                                         p['epsilon'])
        self._period = 1.0 / p['rate']
        self._max_speed = 2.0 * max(p['lambda1'], p['u1_max'])   # [m/s], margin for the ramps

        self._lock = threading.RLock()
        self._goal = None
        self._tip = None
        self._last_cmd = NeedleCommand()
        self._last_cmd_time = -math.inf
        self._last_diag = -math.inf
        self._usable_since = None       # node time since the tip states have been usable
        # written by their callbacks without the lock: each replaces one reference
        self._driver = DriverWatch(p['driver_timeout'], p['driver_timeout'])
        self._registration = RegistrationWatch(topics.BASE_FRAME)

        self._cmd_pub = self.create_publisher(NeedleCommand, topics.NEEDLE_COMMAND, COMMAND)
        self._status_pub = self.create_publisher(ControllerStatus, topics.CONTROLLER_STATUS,
                                                 STREAM)
        self._diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, STREAM)
        self._goal_target_pub = self.create_publisher(PointStamped, topics.GOAL_TARGET, LATCHED)
        self.create_subscription(TipState, topics.TIP_STATE, self._on_tip_state, STREAM)
        self.create_subscription(PointStamped, topics.CONTROLLER_TARGET, self._on_target, STREAM)
        self.create_subscription(JointState, topics.JOINT_STATES, self._on_joints, STREAM)
        self.create_subscription(
            DriverStatus, topics.DRIVER_STATUS,
            lambda m: self._driver.on_status(self._now(), m.motion_enabled,
                                             m.reason or m.lifecycle),
            STREAM)
        self.create_subscription(Registration, topics.TRACKER_REGISTRATION, self._on_registration,
                                 LATCHED)
        self.create_timer(self._period, self._on_timer)
        self._goal_node = Node('needle_controller_goals', context=self.context,
                               start_parameter_services=False)
        self._action = ActionServer(
            self._goal_node, Steer, topics.STEER_ACTION, execute_callback=self._execute,
            goal_callback=lambda _goal: GoalResponse.ACCEPT, cancel_callback=self._on_cancel)
        self._goal_executor = SingleThreadedExecutor(context=self.context)
        self._goal_executor.add_node(self._goal_node)
        self._goal_thread_stop = threading.Event()
        self._goal_thread = threading.Thread(target=self._spin_goals, name='steer_action',
                                             daemon=True)
        self._goal_thread.start()

        warning = bound_warning(p['lambda1'], p['lambda2'], p['curvature'])
        beta = error_bound(p['lambda1'], p['lambda2'], p['curvature'])
        self.get_logger().info(
            f"law {p['law']}: lambda1 {p['lambda1'] * 1e3:.3g} mm/s, lambda2 {p['lambda2']:.4g} "
            f"rad/s, epsilon {math.degrees(p['epsilon']):.3g} deg, k {p['curvature']:.4g} 1/m, "
            f"bound (14) {float(beta) * 1e3:.3g} mm; rate {p['rate']:g} Hz, "
            f"state timeout {p['state_timeout']:g} s, hold timeout {p['hold_timeout']:g} s")
        if warning:
            self.get_logger().warning(warning)

    def _spin_goals(self):
        """Run the action's thread: spin its executor until the node is destroyed."""
        try:
            while not self._goal_thread_stop.is_set() and self.context.ok():
                self._goal_executor.spin_once(timeout_sec=0.05)
        except ExternalShutdownException:
            pass

    def destroy_node(self):
        self._goal_thread_stop.set()
        self._goal_executor.wake()
        self._goal_thread.join(2.0)
        self._action.destroy()
        self._goal_node.destroy_node()
        super().destroy_node()

    # ------------------------------------------------------------------ helpers

    def _now(self):
        return self.get_clock().now().nanoseconds * 1e-9

    def _problem(self, tip, now):
        """Why ``tip`` must not be acted on at node time ``now`` (None: it may)."""
        if tip is None:
            return 'no tip state received'
        if tip.problem:
            return tip.problem
        age = now - tip.stamp
        if age > self.params['state_timeout']:
            return (f'tip state stale: {age:.3f} s old > timeout '
                    f"{self.params['state_timeout']:.3f} s")
        if age < -self.params['state_timeout']:
            return f'tip state stamped {-age:.3f} s in the future'
        return None

    def _publish_command(self, u1, u2, now):
        msg = NeedleCommand(u1=float(u1), u2=float(u2))
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = topics.TIP_FRAME
        self._cmd_pub.publish(msg)
        self._last_cmd, self._last_cmd_time = msg, now

    def _zero(self, now):
        self._publish_command(0.0, 0.0, now)

    def _finish(self, g, code, reason, now, by_client=False):
        """End goal ``g`` (once): command zero at once, resume its execute callback."""
        if not g.active:
            return
        g.code, g.reason, g.by_client, g.t_end = code, reason, by_client, now
        if g.controller is not None:        # the goal started: the needle may have moved
            self._registration.on_goal_end(now)
        self._zero(now)
        text = f'goal {g.id} ended: {reason}; error {_mm(g.e)}'
        # one call site per severity: rclpy refuses a change at a call site
        if code in SUCCEEDED:
            self.get_logger().info(text)
        else:
            self.get_logger().warning(text)
        g.ended.set_result(code)
        self._goal_executor.wake()      # resume the execute callback now

    def _drives_follow(self, g, now):
        """Whether goal ``g`` may steer now as far as the driver goes; holds or ends it if not."""
        problem = self._driver.problem(now)
        lost = g.driver_lost.update(now, None if problem is None else problem[2])
        if problem is None:
            return True
        disabled, why, _ = problem
        timeout = self.params['hold_timeout']
        if disabled:
            self._finish(g, R.REASON_DRIVER_LOST, f'driver lost: {why}', now)
        elif lost >= timeout:
            self._finish(g, R.REASON_DRIVER_LOST,
                         f'driver lost: {why}; {lost:.2f} s in all >= hold_timeout {timeout:g} s',
                         now)
        else:
            self._hold(g, now, why)
        return False

    def _hold(self, g, now, problem, unsettles=True):
        """
        Zero command while the state is unusable; abort after hold_timeout of it.

        ``unsettles``: the problem says the estimate may be wrong (invalid, not finite, the
        driver lost), so success needs settle_time from here; a state merely late does not.
        """
        if unsettles:
            g.settled_since = now
        if g.holding_since is None:
            g.holding_since = now
            self.get_logger().warning(f'goal {g.id} holding: {problem}', throttle_duration_sec=1.0)
        g.hold_reason = problem
        held = now - g.holding_since
        if held >= self.params['hold_timeout']:
            self._finish(g, R.REASON_ABORTED,
                         f'aborted: {problem}; held {held:.2f} s >= hold_timeout '
                         f"{self.params['hold_timeout']:g} s", now)
        else:
            self._zero(now)

    def _abort_on_exception(self, where, exc):
        self.get_logger().error(f'{where}: {exc!r}')
        with self._lock:
            now = self._now()
            if self._goal is not None and self._goal.active:
                self._finish(self._goal, R.REASON_ABORTED,
                             f'aborted: internal error in {where}: {exc!r}', now)
            else:
                self._zero(now)

    # --------------------------------------------------------------- callbacks

    def _on_tip_state(self, msg):
        try:
            tip = _Tip(msg)
            with self._lock:
                self._tip = tip
                now = self._now()
                usable = self._problem(tip, now) is None
                if not usable:
                    self._usable_since = None
                elif self._usable_since is None:
                    self._usable_since = now
                g = self._goal
                if g is None or not g.active:
                    return
                if not self._drives_follow(g, now):
                    return
                problem = self._problem(tip, now)
                if problem:
                    self._hold(g, now, problem, unsettles=bool(tip.problem))
                else:
                    self._steer(g, tip, now)
        except Exception as exc:  # never leave the needle moving on a bug
            self._abort_on_exception('tip state callback', exc)

    def _steer(self, g, tip, now):
        t = tip.stamp - g.t0
        if g.trajectory is not None:
            p_d, v_d = g.trajectory.at(t)
            speed = float(np.linalg.norm(v_d))
        else:
            p_d, speed = g.target, 0.0
        previous_stamp, previous_p, previous_depth = g.previous
        # the joints explain at most what the drives can do: a jump of theirs explains nothing
        reach = self._max_speed * max(tip.stamp - previous_stamp, 0.0)
        moved = np.linalg.norm(tip.p - previous_p)
        inserted = min(abs(tip.depth - previous_depth), reach)
        g.previous = (tip.stamp, tip.p, tip.depth)
        # a fused sample may correct the estimate by a few of its own standard deviations
        allowed = self.params['max_unexplained_jump'] + JUMP_SIGMAS * tip.position_sigma
        if moved - inserted > allowed:
            self._finish(g, R.REASON_ESTIMATE_UNRELIABLE,
                         f'estimate unreliable: the tip estimate moved {moved * 1e3:.3f} mm with '
                         f'{inserted * 1e3:.3f} mm of insertion (allowed {allowed * 1e3:.3f} mm: '
                         f"max_unexplained_jump {self.params['max_unexplained_jump'] * 1e3:g} mm "
                         f'+ {JUMP_SIGMAS:g} sigma of the estimate)', now)
            return
        e = tip_error(tip.r, tip.p, p_d)
        g.controller.set_measured(tip.depth - g.depth0, tip.theta - g.theta0)
        u1, u2 = g.controller.update(t, e, speed)
        g.e = e
        stop = Stop(int(g.controller.reason))
        if stop != Stop.RUNNING:
            code, why = STOP_TO_RESULT[stop]
            criteria = g.controller.criteria
            why = why.format(tolerance=criteria.tolerance * 1e3,
                             depth_limit=criteria.depth_limit * 1e3)
            self._finish(g, *self._judged(g, code,
                                          f'{why}; ||e|| = {np.linalg.norm(e) * 1e3:.3f} mm', now),
                         now)
        elif g.trajectory is not None and t >= g.trajectory.end:
            self._finish(g, *self._judged(g, R.REASON_TRAJECTORY_END,
                                          f'trajectory end at t = {g.trajectory.end:.3f} s', now),
                         now)
        else:
            self._publish_command(u1, u2, now)
            if g.holding_since is not None:
                self.get_logger().info(f'goal {g.id} resumed after {now - g.holding_since:.3f} s',
                                       throttle_duration_sec=1.0)
            g.holding_since, g.hold_reason = None, ''

    def _judged(self, g, code, why, now):
        """
        (code, reason) of a goal that stopped with ``code``.

        Success needs a settled estimate and, for e_z <= 0, an error within the goal's radius.
        """
        settled, settle_time = now - g.settled_since, self.params['settle_time']
        if code not in SUCCEEDED:
            return code, why
        if settled < settle_time:
            return (R.REASON_ESTIMATE_UNRELIABLE,
                    f'estimate unreliable: {why}, but the tip state was held {settled:.3f} s '
                    f'before the end (settle_time {settle_time:g} s)')
        norm = float(np.linalg.norm(g.e))
        if code in (R.REASON_PASSED_TARGET, R.REASON_TRAJECTORY_END) and not norm <= g.radius:
            return (R.REASON_MISSED,
                    f'missed: {why}, ||e|| = {norm * 1e3:.3f} mm outside {g.radius * 1e3:.3f} mm '
                    '(the goal tolerance, or success_tolerance or the bound (14))')
        return code, why

    def _on_joints(self, msg):
        """
        Take a joint state: it counts as of its stamp, but never later than it came.

        A stamp ahead of this node's clock must not make the joints look fresh after they stop.
        """
        self._driver.on_joints(min(stamp_to_sec(msg.header.stamp), self._now()))

    def _on_registration(self, msg):
        with self._lock:
            self._registration.on_registration(stamp_to_sec(msg.header.stamp), msg.child_frame_id)
        self.get_logger().info(
            f"registration of '{msg.header.frame_id}' to '{msg.child_frame_id}' received: "
            f'{msg.samples} samples, spread {msg.position_spread * 1e3:.3f} mm, '
            f'{math.degrees(msg.tangent_spread):.3f} deg; '
            f'insertion joint {msg.insertion_joint * 1e3:.1f} mm')

    def _on_target(self, msg):
        p_d = xyz(msg.point)
        with self._lock:
            g = self._goal
            if g is None or not g.active or g.mode != Steer.Goal.MODE_MOVING_POINT:
                return
            if msg.header.frame_id not in ('', topics.BASE_FRAME):
                self.get_logger().warning(f"target in frame '{msg.header.frame_id}' ignored "
                                          f"(need '{topics.BASE_FRAME}')",
                                          throttle_duration_sec=1.0)
            elif not np.isfinite(p_d).all():
                self.get_logger().warning('non-finite target ignored', throttle_duration_sec=1.0)
            else:
                g.target = p_d
                self._publish_goal_target(p_d)

    def _publish_goal_target(self, p_d):
        msg = PointStamped(point=point(p_d))
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = topics.BASE_FRAME
        self._goal_target_pub.publish(msg)

    def _on_timer(self):
        try:
            with self._lock:
                now = self._now()
                if self._problem(self._tip, now) is not None:
                    self._usable_since = None
                g = self._goal
                if g is not None and g.active:
                    if self._drives_follow(g, now):
                        problem = self._problem(self._tip, now)
                        if problem:
                            self._hold(g, now, problem,
                                       unsettles=self._tip is None or bool(self._tip.problem))
                        elif now - self._last_cmd_time > 1.5 * self._period:
                            # zero-order hold, original stamp
                            self._cmd_pub.publish(self._last_cmd)
                            self._last_cmd_time = now
                    if g.active and now - g.last_feedback >= FEEDBACK_PERIOD:
                        g.last_feedback = now
                        g.handle.publish_feedback(self._feedback(g))
                elif not self._others_command():
                    self._zero(now)
                status = self._status()
            self._status_pub.publish(status)
            if now - self._last_diag >= DIAGNOSTICS_PERIOD:
                self._last_diag = now
                self._diag_pub.publish(self._diagnostics(status))
        except Exception as exc:
            self._abort_on_exception('timer', exc)

    # ------------------------------------------------------------------ action

    def _others_command(self) -> bool:
        """Whether another node publishes on the command topic (this node's publisher aside)."""
        return self.count_publishers(topics.NEEDLE_COMMAND) > 1

    def _commands_unmatched(self) -> str:
        """
        Why a command published now would not reach the driver alone ('' when it would).

        A subscription appears in the ROS graph before DDS has matched it with
        this publisher; a command sent in between is lost, and a goal's first
        command reached the bus seconds late. So a goal waits (NOT_READY) until
        the topic has a subscriber and every subscriber it has is matched, and
        while another node publishes on it (its commands and this node's would
        interleave).
        """
        if self._others_command():
            infos = self.get_publishers_info_by_topic(topics.NEEDLE_COMMAND)
            others = ', '.join(sorted({i.node_name for i in infos} - {NODE_NAME})) or 'unnamed'
            return (f'another node publishes on {topics.NEEDLE_COMMAND} ({others}): '
                    'it has the needle until it ends')
        subscribers = len(self.get_subscriptions_info_by_topic(topics.NEEDLE_COMMAND))
        if subscribers == 0:
            return f'nobody subscribes to {topics.NEEDLE_COMMAND} yet'
        if self._cmd_pub.get_subscription_count() < subscribers:
            return (f'the command publisher has not matched every subscriber of '
                    f'{topics.NEEDLE_COMMAND} yet')
        return ''

    def _start(self, handle, now):
        """Return a goal record for ``handle``; refused (ended) when it cannot be steered."""
        g = _Goal(handle, now)
        req, p = handle.request, self.params
        g.law_name = 'trajectory' if req.mode == Steer.Goal.MODE_TRAJECTORY else self._law_name
        tip = self._tip
        problem = self._problem(tip, now)
        driver = self._driver.problem(now)
        depth_limit = (req.max_insertion_depth if req.max_insertion_depth != 0
                       else p['max_insertion_depth'])
        tolerance = req.tolerance if req.tolerance != 0 else p['tolerance']
        refusal, code = None, R.REASON_REFUSED
        unmatched = self._commands_unmatched()
        unregistered = self._registration.problem() if p['require_registration'] else None
        if problem or driver or unmatched:
            code = R.REASON_NOT_READY
            refusal = (f'no valid fresh tip state: {problem}' if problem else
                       f'drives not ready: {driver[1]}' if driver else unmatched)
        elif unregistered:
            code = R.REASON_NOT_REGISTERED
            refusal = (f'not registered: {unregistered}; register the tracker '
                       f'({topics.TRACKER_REGISTER}) with the needle at rest before each goal')
        elif not (math.isfinite(depth_limit) and 0 < depth_limit <= p['max_insertion_depth']):
            refusal = (f'max_insertion_depth {req.max_insertion_depth!r} m not in '
                       f"(0, {p['max_insertion_depth']:g}] m (0 = the controller's limit)")
        elif not (math.isfinite(tolerance) and tolerance >= 0):
            refusal = f'tolerance {req.tolerance!r} m is not finite and >= 0'
        elif req.mode in (Steer.Goal.MODE_POINT, Steer.Goal.MODE_MOVING_POINT):
            g.target = xyz(req.target)
            g.e = tip_error(tip.r, tip.p, g.target)
            reach = check_target(g.e, p['curvature'], depth_limit, self._turn_law)
            if not reach.ok:
                refusal = reach.message
            else:
                g.controller = Controller(self._point_law,
                                          StopCriteria(tolerance, depth_limit, True))
        elif req.mode == Steer.Goal.MODE_TRAJECTORY:
            try:
                g.trajectory = Trajectory.from_samples(
                    [stamp_to_sec(q.time_from_start) for q in req.trajectory],
                    [xyz(q.position) for q in req.trajectory],
                    [xyz(q.velocity) for q in req.trajectory])
            except ValueError as exc:
                refusal = str(exc)
            else:
                g.e = tip_error(tip.r, tip.p, g.trajectory.at(0.0)[0])
                # tracking (22): no stop at e_z <= 0 nor at a tolerance; ends at the last time
                g.controller = Controller(self._tracking_law,
                                          StopCriteria(0.0, depth_limit, False))
        else:
            refusal = f'unknown mode {req.mode}'
        if refusal:
            self._finish(g, code, f'refused: {refusal}', now)
        else:
            g.depth0, g.theta0 = tip.depth, tip.theta
            g.previous = (tip.stamp, tip.p, tip.depth)
            g.settled_since = self._usable_since if self._usable_since is not None else now
            beta = float(error_bound(p['lambda1'], p['lambda2'], p['curvature']))
            g.radius = tolerance if tolerance > 0 else max(p['success_tolerance'],
                                                           beta if math.isfinite(beta)
                                                           else 0.0)
            what = (f'trajectory of {len(req.trajectory)} points, {g.trajectory.end:.2f} s'
                    if g.trajectory is not None else f'target {_mm(g.target)}')
            self.get_logger().info(f'goal {g.id} accepted ({g.law_name}): {what}; '
                                   f'initial error {_mm(g.e)}, depth limit '
                                   f'{depth_limit * 1e3:.1f} mm')
        return g

    async def _execute(self, handle):
        """Run one goal: start (or refuse) it, await its end, report the result."""
        with self._lock:
            now = self._now()
            old = self._goal
            if old is not None and old.active:
                self._finish(old, R.REASON_CANCELED, 'preempted by a new goal', now)
            try:
                g = self._start(handle, now)
            except Exception as exc:  # a bug must not leave the client waiting
                self.get_logger().error(f'goal start: {exc!r}')
                g = _Goal(handle, now)
                self._finish(g, R.REASON_REFUSED, f'refused: internal error: {exc!r}', now)
            self._goal = g
            if g.target is not None and np.isfinite(g.target).all():
                self._publish_goal_target(g.target)
        try:
            await g.ended
            with self._lock:
                result = self._result(g)
            # a client's cancel: the server marked the goal CANCELING right after the cancel
            # callback returned, before this coroutine resumed (one thread)
            if handle.is_cancel_requested and g.code == R.REASON_CANCELED:
                handle.canceled()
            elif g.code in SUCCEEDED:
                handle.succeed()
            else:
                handle.abort()
            return result
        finally:
            g.returned = True

    def _on_cancel(self, handle):
        with self._lock:
            g = self._goal
            if g is None or not g.active or g.handle is not handle:
                return CancelResponse.REJECT
            self._finish(g, R.REASON_CANCELED, 'canceled by the client', self._now(),
                         by_client=True)
        return CancelResponse.ACCEPT

    def on_shutdown(self):
        """
        End any goal and command zero; node_main calls this while the context is up.

        Waits a little so that the ended goal's execute callback returns (in the
        action's thread) and its result reaches the client.
        """
        with self._lock:
            now = self._now()
            g = self._goal
            if g is not None and g.active:
                self._finish(g, R.REASON_ABORTED, 'aborted: controller shutting down', now)
            else:
                self._zero(now)
        if g is not None:
            end = time.monotonic() + 1.0
            while time.monotonic() < end and not g.returned:
                time.sleep(0.01)
            time.sleep(0.1)

    # ---------------------------------------------------------------- messages

    def _result(self, g):
        e = g.e
        depth = float(g.controller.depth) if g.controller is not None else 0.0
        return Steer.Result(reason_code=g.code, reason=g.reason, final_error=vector3(e),
                            final_error_norm=float(np.linalg.norm(e)), insertion_depth=depth,
                            duration=float(g.t_end - g.t0))

    def _feedback(self, g):
        return Steer.Feedback(error=vector3(g.e), error_norm=float(np.linalg.norm(g.e)),
                              sigma=float(sigma(g.e)), theta=float(g.controller.state.theta),
                              insertion_depth=float(g.controller.depth))

    def _bound(self):
        """(beta [m] or NaN, warning or None) for the gains and the curvature estimate."""
        p, tip = self.params, self._tip
        k = (tip.curvature
             if tip is not None and math.isfinite(tip.curvature) and tip.curvature > 0
             else p['curvature'])
        beta = float(error_bound(p['lambda1'], p['lambda2'], k))
        return (beta if math.isfinite(beta) else math.nan), bound_warning(p['lambda1'],
                                                                          p['lambda2'], k)

    def _status(self):
        s = ControllerStatus()
        s.header.stamp = self.get_clock().now().to_msg()
        s.header.frame_id = topics.TIP_FRAME
        g = self._goal
        e = np.full(3, np.nan)
        if g is None:
            s.state, s.reason, s.law = ControllerStatus.STATE_IDLE, 'no goal', self._law_name
        else:
            s.law, e = g.law_name, g.e
            if g.active:
                if g.holding_since is not None:
                    s.state, s.reason = ControllerStatus.STATE_HOLDING, g.hold_reason
                else:
                    s.state = ControllerStatus.STATE_STEERING
                    s.reason = (f'tracking trajectory (22), {g.trajectory.end:.2f} s'
                                if g.trajectory is not None else f'steering to {_mm(g.target)}')
            else:
                s.state = (ControllerStatus.STATE_REFUSED if g.code in REFUSED
                           else ControllerStatus.STATE_DONE)
                s.reason = g.reason
            if g.controller is not None:
                s.theta = float(g.controller.state.theta)
                s.rotation_unwinding = bool(g.controller.state.limiting)
        s.error = vector3(e)
        s.error_norm = float(np.linalg.norm(e))
        s.sigma = float(sigma(e))
        s.beta, warning = self._bound()
        if warning:
            s.reason += f'; WARNING: {warning}'
        s.u1, s.u2 = self._last_cmd.u1, self._last_cmd.u2
        return s

    def _diagnostics(self, status):
        names = {ControllerStatus.STATE_IDLE: 'idle', ControllerStatus.STATE_STEERING: 'steering',
                 ControllerStatus.STATE_HOLDING: 'holding', ControllerStatus.STATE_DONE: 'done',
                 ControllerStatus.STATE_REFUSED: 'refused'}
        level = DiagnosticStatus.WARN if ('WARNING' in status.reason
                                          or status.state == ControllerStatus.STATE_HOLDING) \
            else DiagnosticStatus.OK
        d = DiagnosticStatus(level=level, name=self.get_fully_qualified_name(),
                             message=status.reason,
                             hardware_id='needle_controller')
        d.values = [KeyValue(key='state', value=names.get(status.state, str(status.state))),
                    KeyValue(key='law', value=status.law),
                    KeyValue(key='beta_m', value=repr(status.beta)),
                    KeyValue(key='error_norm_m', value=repr(status.error_norm))]
        out = DiagnosticArray(status=[d])
        out.header.stamp = status.header.stamp
        return out


main = main_for(ControllerNode, NODE_NAME, SPEC, executor=EVENTS)
