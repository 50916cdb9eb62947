"""
ROS node of the NDI Aurora: the link, FrameClock and the registration wired to topics.

The link runs in a child process (``aurora_worker``: ndicapy can crash on a
corrupted reply), which polls every ``poll_period`` on average and, on a
link failure, reopens the link every ``reconnect_period``; a child that dies
is started again after ``reconnect_period``. A thread reads its reports;
nothing is published from a failed exchange. A watchdog kills the child when
a poll goes unanswered for ``reply_timeout`` or a connect sequence takes
longer than ``connect_timeout`` (a silent link: ndicapi would wait 5 s per
command, and again for each command sent into the silence) and starts a new
one at once, so that tracking resumes soon after the link answers again. Each new frame (its frame
number changed; a repeat is not one) gives, stamped with the frame clock's
measurement time (not the host time after the read) on the node clock
(``needle_common.node_clock``; the watchdog of the link's replies stays on
the steady clock):

- ``/tracker/raw_sample`` (TrackerSample, frame aurora): the tip coil;
  ``visible`` false (position and tangent NaN) when the coil is missing, out
  of volume or otherwise void;
- ``/tracker/raw_target`` (PointStamped, aurora): the target coil, if a
  ``target_handle`` is set and the coil is visible;
- once registered, the same in needle_base on ``/tracker/tip_sample`` and
  ``/tracker/target``.

``~/register`` (std_srvs/Trigger; served by the node ``needle_tracker_registrar``
on an executor of its own, as it waits for samples) averages the next ``registration.samples``
visible tip samples (Sec. IX-B), with the latest joints of
``/joint_states`` (taken from their subscription's queue then: no callback per joint
state), and publishes the Registration on
``/tracker/registration`` (transient local) and, as the frame ``needle_base`` in
``aurora``, on ``tf_static`` (the latest registration only: a new one replaces the
frame, as a static broadcaster's newer transform does); it answers with the figures, or
refuses naming the cause (not connected, no fresh joint state, joints moved,
too few samples in ``registration.duration``, a spread above its limit).
``/diagnostics`` at 1 Hz: connected or why not, slow replies, status bits by
name, counts of frames, repeats, failures by kind, reconnections and link
process restarts, the longest reply time of the period, and the p50 and p99
of the delay from reading a reply (in the child) to publishing its sample
(``publish_delay``) and of its part up to the report's arrival in the node
(``link_delay``: decode, encoding, pipe).
"""
import collections
import math
import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped, Quaternion, Transform
from needle_common import topics
from needle_common.conversions import sec_to_stamp, stamp_to_sec, transform_stamped, vector3
from needle_common.node_clock import on_node_clock
from needle_common.node_main import EVENTS, main_for
from needle_common.param_spec import ConfigError
from needle_common.qos import COMMAND, LATCHED, SENSOR, STREAM, TF_STATIC
from needle_common.ros_params import declare
from needle_model.so3 import quat_from_matrix
from needle_steering_msgs.msg import Registration, TrackerSample
import numpy as np
from rclpy.exceptions import InvalidHandle
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Header
from std_srvs.srv import Trigger
from tf2_msgs.msg import TFMessage

from . import tracker_status as ts
from .aurora_link import CrcError, DeviceGone, ErrorReply, LinkConfig, LinkTimeout, SetupError
from .aurora_worker import LinkProcess, WorkerConfig
from .frame_clock import FrameClock
from .parameters import SPEC
from .registration import register, RegistrationError, RestLimits

NODE_NAME = 'needle_tracker'

#: Counter of each kind of link failure (by the name the worker reports), for diagnostics.
FAILURES = {kind.__name__: name for kind, name in (
    (LinkTimeout, 'timeouts'), (CrcError, 'crc_errors'), (ErrorReply, 'error_replies'),
    (DeviceGone, 'device_errors'), (SetupError, 'setup_errors'))}
#: A reply that takes longer is reported as slow: a TX reply of two coils is about
#: 200 bytes (17 ms at 115200 Bd) and the Aurora measures a frame every 25 ms.
SLOW_REPLY = 0.1
#: No reply, or no new frame while the polls are answered, for longer is reported
#: (an Aurora frame every 25 ms).
STUCK_FRAME = 0.2
#: The process's GIL switch interval [s] (Python's default: 5 ms).
SWITCH_INTERVAL = 0.0005
#: Frames whose read-to-publish delays are summarised in diagnostics: the last 10 s at 40 Hz,
#: so that a figure taken at the end of an insertion covers it and not the node's start-up.
DELAY_WINDOW = 400
#: The joint states' node serves no type descriptions: no executor spins it to answer.
NO_TYPE_SERVICE = Parameter('start_type_description_service', value=False)


class Refusal(Exception):
    """Why ~/register is refused."""


class _Collection:
    """Visible tip samples gathered for one registration."""

    def __init__(self, wanted: int):
        self.wanted, self.positions, self.tangents = wanted, [], []
        self.last_stamp = math.nan
        self.done = threading.Event()


class TrackerNode(Node):
    """needle_tracker: NDI Aurora -> TrackerSample (aurora; needle_base once registered)."""

    def __init__(self):
        super().__init__(NODE_NAME)
        p = self.params = declare(self, SPEC)
        tip, target = p['tip_handle'], p['target_handle']
        if target == tip:
            raise ConfigError(f"parameter 'target_handle' = {target}: the tip coil's handle")
        self.tip, self.target = tip, target
        self.worker = LinkProcess(WorkerConfig(
            LinkConfig(p['device'], (tip, target) if target else (tip,), p['baud'],
                       p['coil_axis'], p['reply_format']),
            p['poll_period'], p['reconnect_period'], p['reply_timeout']))
        self.clock = FrameClock(p['frame_clock.window'], p['frame_clock.reset_tolerance'])
        self.limits = RestLimits(p['registration.samples'], p['registration.max_position_spread'],
                                 p['registration.max_tangent_spread'])
        self.registration = None
        self.counts = dict.fromkeys(['frames', 'repeated_frames', 'reconnections',
                                     'link_process_restarts', *FAILURES.values()], 0)
        self.connected, self.reason = False, 'not opened yet'
        self.last_frame = None
        self.last_number = None
        self.connected_once = False
        self.joints = None                  # the latest JointState, serialized
        self.collection = None
        self.lock = threading.Lock()
        self.awaited = None                 # (since [monotonic], what, timeout [s]): watchdog
        self.killed_because = None          # why the watchdog killed the link process
        self.reply_time_max = 0.0           # s, since the last diagnostics
        self.new_frame_at = math.nan        # monotonic time of the last new frame
        self.reply_at = math.nan            # ... of the last reply (a new frame or a repeat)
        self.bad_replies = 0                # with a bad CRC, since the last diagnostics
        # from reading a reply (in the link process) to publishing its raw sample, and the part
        # of it up to the report's arrival here (decode, encoding, pipe) [s]
        self.publish_delays = collections.deque(maxlen=DELAY_WINDOW)
        self.link_delays = collections.deque(maxlen=DELAY_WINDOW)
        self.report_at = math.nan           # monotonic time the report in hand was read

        # (sample, target point) per frame, filled for each frame: a publish copies the
        # message, and filling one costs an eighth of building one
        self.messages = {frame: (TrackerSample(header=Header(frame_id=frame)),
                                 PointStamped(header=Header(frame_id=frame)))
                         for frame in (topics.TRACKER_FRAME, topics.BASE_FRAME)}
        self.raw_pub = self.create_publisher(TrackerSample, topics.TRACKER_RAW_SAMPLE, SENSOR)
        self.raw_target_pub = self.create_publisher(PointStamped, topics.TRACKER_RAW_TARGET,
                                                    SENSOR)
        self.sample_pub = self.create_publisher(TrackerSample, topics.TRACKER_SAMPLE, SENSOR)
        self.target_pub = self.create_publisher(PointStamped, topics.TRACKER_TARGET, SENSOR)
        self.registration_pub = self.create_publisher(Registration, topics.TRACKER_REGISTRATION,
                                                      LATCHED)
        self.tf_static_pub = self.create_publisher(TFMessage, topics.TF_STATIC, TF_STATIC)
        self.diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, STREAM)
        # The joints matter only to a registration: the joint states (100 Hz) wait in their
        # subscription's queue (the latest only) on a node no executor spins, and a
        # registration takes them, so that no callback per joint state holds the GIL that the
        # frame reader waits for.
        self.joint_reader = Node(f'{NODE_NAME}_joints', namespace=self.get_namespace(),
                                 context=self.context, start_parameter_services=False,
                                 parameter_overrides=[NO_TYPE_SERVICE])
        self.joint_sub = self.joint_reader.create_subscription(   # COMMAND: the newest only
            JointState, topics.JOINT_STATES, lambda _msg: None, COMMAND, raw=True)
        self.create_timer(1.0, self.publish_diagnostics)
        self.create_timer(0.05, self.watch_link)
        # A registration waits seconds for its samples, while the link's watchdog and
        # diagnostics must go on: ~/register (this node's name) and the
        # registration on start are served by a node and an executor of their own. This
        # node then runs on the EventsExecutor, which costs a quarter of the CPU of
        # rclpy's multi-threaded one (docs/figures.md, "Where the time goes").
        self.registrar = Node(f'{NODE_NAME}_registrar', namespace=self.get_namespace(),
                              context=self.context, start_parameter_services=False)
        self.registrar.create_service(Trigger, f'{self.get_fully_qualified_name()}/register',
                                      self.on_register)
        self.on_start_timer = None
        if p['registration.on_start']:
            self.on_start_timer = self.registrar.create_timer(0.5, self.register_on_start)
        self.registrar_executor = SingleThreadedExecutor(context=self.context)
        self.registrar_executor.add_node(self.registrar)
        threading.Thread(target=self.registrar_executor.spin, name='registrar',
                         daemon=True).start()
        self.stop = threading.Event()
        self.worker_lock = threading.Lock()     # a worker is started only while not stopping
        self.reader = threading.Thread(target=self.read_reports, name='aurora_link', daemon=True)
        self.reader.start()

    # --- the link process's reports ---------------------------------------------------------

    def read_reports(self):
        """Run the link process and act on its reports; start a new one when it dies."""
        # a report waits for the GIL behind the executor's threads: hand it over sooner than
        # Python's 5 ms switch interval, so that a sample is published as it is read
        sys.setswitchinterval(SWITCH_INTERVAL)
        handlers = {'opening': self.on_opening, 'connected': self.on_connected,
                    'frame': self.on_frame, 'repeated': self.on_repeated,
                    'bad_reply': self.on_bad_reply,
                    'failed': self.on_failed}
        while True:
            with self.worker_lock:
                if self.stop.is_set():
                    return
                self.worker.start()
            report = self.worker.read()
            while report is not None:
                self.report_at = time.monotonic()
                handlers[report[0]](*report[1:])
                report = self.worker.read()
            self.awaited = None
            if self.stop.is_set():
                return
            self.connected = False
            ended = self.worker.ended()
            if self.killed_because:     # waited reply_timeout already: a new one at once
                self.reason, self.killed_because = self.killed_because, None
                self.get_logger().error(f'{self.reason}; a new link process')
                continue
            self.counts['link_process_restarts'] += 1
            self.reason = f'link process {ended}'
            self.get_logger().error(f'{self.reason}; a new one in '
                                    f"{self.params['reconnect_period']:g} s")
            if self.stop.wait(self.params['reconnect_period']):
                return

    def watch_link(self):
        """Timer: kill the link process when the reply it waits for is overdue."""
        awaited = self.awaited
        if awaited is None or time.monotonic() < awaited[0] + awaited[2] or self.killed_because:
            return
        self.counts['timeouts'] += 1
        self.connected = False
        self.killed_because = self.reason = \
            f'no reply to {awaited[1]} within {awaited[2]:g} s: link silent'
        self.worker.kill()

    def expect(self, what: str, timeout: float):
        """Arm the watchdog: the next report within ``timeout`` s, or the link is silent."""
        self.awaited = (time.monotonic(), what, timeout)     # the text is made only if it fires

    def on_repeated(self, number, repeats: int):
        self.expect('a poll', self.params['reply_timeout'])
        self.reply_at = time.monotonic()

    def on_bad_reply(self, text: str):
        self.expect('a poll', self.params['reply_timeout'])
        self.reply_at = time.monotonic()
        self.counts['crc_errors'] += 1
        self.bad_replies += 1
        self.get_logger().warning(f'reply dropped: {text}', throttle_duration_sec=10.0)

    def on_opening(self):
        self.expect('the connect sequence', self.params['connect_timeout'])

    def on_failed(self, kind: str, text: str):
        self.awaited = None
        self.counts[FAILURES[kind]] += 1
        self.connected, self.reason = False, text
        self.get_logger().warning(
            f"{text}; reopening every {self.params['reconnect_period']:g} s",
            throttle_duration_sec=10.0)

    def on_connected(self, first):
        self.expect('a poll', self.params['reply_timeout'])
        self.new_frame_at = self.reply_at = first.receive_monotonic
        self.clock.reset()
        self.last_frame, self.last_number = first, first.frame_number   # measured before tracking
        if self.connected_once:
            self.counts['reconnections'] += 1
        self.connected_once = True
        self.connected, self.reason = True, 'connected'
        p = self.params
        self.get_logger().info(f"tracking on {p['device']} ({p['reply_format'].upper()}, "
                               f"{p['baud']} Bd)")

    def on_frame(self, frame, repeats: int, reply_time: float):
        self.expect('a poll', self.params['reply_timeout'])
        self.reply_time_max = max(self.reply_time_max, reply_time)
        self.new_frame_at = self.reply_at = frame.receive_monotonic
        self.last_frame, self.last_number = frame, frame.frame_number
        number = self.last_number
        self.counts['frames'] += 1
        self.counts['repeated_frames'] += repeats
        measured = self.clock.stamp(number, frame.receive_monotonic) \
            - self.params['frame_clock.latency']
        measured = on_node_clock(self.get_clock(), frame.wall(measured))
        if measured is None:                # use_sim_time before the first /clock: no stamp
            return
        stamp = sec_to_stamp(measured)
        tip = frame.coils[self.tip]
        target = frame.coils.get(self.target)
        target = target if target is not None and target.visible else None
        reg = self.registration
        raw, base = self.messages[topics.TRACKER_FRAME], self.messages[topics.BASE_FRAME]
        self.raw_pub.publish(self.sample(raw[0], stamp, tip.position, tip.axis, tip, number))
        self.publish_delays.append(time.monotonic() - frame.receive_monotonic)
        self.link_delays.append(self.report_at - frame.receive_monotonic)
        if target:
            self.raw_target_pub.publish(self.target_point(raw[1], stamp, target.position))
        if reg is not None:
            self.sample_pub.publish(self.sample(base[0], stamp,
                                                *reg.sample(tip.position, tip.axis), tip, number))
            if target:
                self.target_pub.publish(self.target_point(base[1], stamp,
                                                          reg.point(target.position)))
        with self.lock:
            c = self.collection
            if c is not None and tip.visible and not c.done.is_set():
                c.positions.append(tip.position)
                c.tangents.append(tip.axis)
                c.last_stamp = stamp_to_sec(stamp)
                if len(c.positions) >= c.wanted:
                    c.done.set()
        self.clock.refit()      # the frame clock takes this frame in, its samples out

    @staticmethod
    def sample(msg, stamp, position, tangent, coil, number) -> TrackerSample:
        """Fill ``msg`` (one of :attr:`messages`) with a tip sample; return it."""
        msg.header.stamp = stamp
        p, t = msg.position, msg.tangent
        p.x, p.y, p.z = map(float, position)
        t.x, t.y, t.z = map(float, tangent)
        msg.rms_error, msg.visible = float(coil.rms_error), coil.visible
        msg.frame_number = number & 0xFFFFFFFF
        return msg

    @staticmethod
    def target_point(msg, stamp, position) -> PointStamped:
        """Fill ``msg`` (one of :attr:`messages`) with a target point; return it."""
        msg.header.stamp = stamp
        msg.point.x, msg.point.y, msg.point.z = map(float, position)
        return msg

    # --- registration ---------------------------------------------------------------------

    def now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def take_joints(self):
        """Keep the latest joint state that came since the last call (serialized)."""
        handle = self.joint_sub.handle
        try:
            with handle:
                while (taken := handle.take_message(JointState, True)) is not None:
                    self.joints = taken[0]
        except InvalidHandle:
            raise Refusal('the node is shutting down') from None

    def fresh_joints(self):
        """Return the latest (insertion, rotation) joints; Refusal when there is none fresh."""
        limit = self.params['registration.max_joint_age']
        self.take_joints()
        if self.joints is None:
            raise Refusal(f'no joint state on {topics.JOINT_STATES}')
        msg = deserialize_message(self.joints, JointState)
        names = list(msg.name)
        try:
            i, r = names.index(topics.INSERTION_JOINT), names.index(topics.ROTATION_JOINT)
            joints = (float(msg.position[i]), float(msg.position[r]))
        except (ValueError, IndexError):
            raise Refusal(f'the latest joint state on {topics.JOINT_STATES} has no '
                          f'{topics.INSERTION_JOINT}/{topics.ROTATION_JOINT} positions: names '
                          f'{names}, {len(msg.position)} positions') from None
        if not all(map(math.isfinite, joints)):
            raise Refusal(f'the latest joint state on {topics.JOINT_STATES} is not finite: '
                          f'{topics.INSERTION_JOINT} {joints[0]}, {topics.ROTATION_JOINT} '
                          f'{joints[1]}')
        age = self.now() - stamp_to_sec(msg.header.stamp)
        if age > limit:
            raise Refusal(f'the latest joint state on {topics.JOINT_STATES} is {age:.3f} s old '
                          f'(registration.max_joint_age {limit:g} s)')
        return joints

    def on_register(self, request, response):
        try:
            response.message = self.publish_registration(*self.take_registration())
        except Refusal as exc:
            response.success, response.message = False, f'registration refused: {exc}'
            self.get_logger().warning(response.message)
            return response
        response.success = True
        return response

    def register_on_start(self):
        """Timer (registration.on_start): register once, as soon as a registration is taken."""
        if self.registration is not None:
            self.on_start_timer.cancel()
            return
        try:
            self.publish_registration(*self.take_registration())
        except Refusal as exc:
            self.get_logger().info(f'registration on start: not yet ({exc})',
                                   throttle_duration_sec=5.0)

    def publish_registration(self, reg, stamp) -> str:
        """Use ``reg`` from now on, publish it, log and return what it is."""
        self.registration = reg
        msg = self.registration_message(reg, stamp)
        self.registration_pub.publish(msg)
        # this node's only static frame: each message holds them all (transient local, depth 1)
        self.tf_static_pub.publish(TFMessage(
            transforms=[transform_stamped(msg.header, msg.child_frame_id, msg.transform)]))
        text = (
            f'registered from {reg.samples} samples: position spread '
            f'{reg.position_spread * 1e3:.3f} mm, tangent spread {reg.tangent_spread:.4f} rad; '
            f'origin {reg.origin.round(5).tolist()} m, axis '
            f'{reg.rotation[:, 2].round(4).tolist()} in aurora; insertion '
            f'{reg.insertion_joint:.4f} m, rotation {reg.rotation_joint:.4f} rad, '
            f'bevel offset {reg.bevel_offset:.4f} rad')
        self.get_logger().info(text)
        return text

    def take_registration(self):
        """Average the next visible tip samples at rest: (Registration, stamp), or Refusal."""
        p = self.params
        with self.lock:
            if self.collection is not None:
                raise Refusal('a registration is being taken already')
            if not self.connected:
                raise Refusal(f'tracker not connected ({self.reason})')
            start = self.fresh_joints()
            c = self.collection = _Collection(p['registration.samples'])
        try:
            done = c.done.wait(p['registration.duration'])
        finally:
            with self.lock:
                self.collection = None
        if self.stop.is_set():
            raise Refusal('the node is shutting down')
        if not done:
            tip = self.last_frame.coils[self.tip].state if self.last_frame else 'no frame'
            raise Refusal(f'{len(c.positions)} of {c.wanted} visible tip samples within '
                          f"{p['registration.duration']:g} s (tip coil: {tip})")
        insertion, rotation = self.fresh_joints()
        moved = (abs(insertion - start[0]), abs(rotation - start[1]))
        if moved[0] > self.limits.max_position_spread or moved[1] > self.limits.max_tangent_spread:
            raise Refusal(f'the joints moved meanwhile: insertion by {moved[0]:.5f} m, rotation '
                          f'by {moved[1]:.4f} rad: the needle is not at rest')
        try:
            reg = register(c.positions, c.tangents, rotation, insertion, p['bevel_offset'],
                           self.limits)
        except RegistrationError as exc:
            raise Refusal(str(exc)) from None
        return reg, c.last_stamp

    @staticmethod
    def registration_message(reg, stamp: float) -> Registration:
        x, y, z, w = quat_from_matrix(reg.rotation)
        msg = Registration(child_frame_id=topics.BASE_FRAME,
                           transform=Transform(translation=vector3(reg.origin),
                                               rotation=Quaternion(x=x, y=y, z=z, w=w)),
                           samples=reg.samples, position_spread=reg.position_spread,
                           tangent_spread=reg.tangent_spread,
                           insertion_joint=reg.insertion_joint,
                           rotation_joint=reg.rotation_joint, bevel_offset=reg.bevel_offset)
        msg.header.stamp, msg.header.frame_id = sec_to_stamp(stamp), topics.TRACKER_FRAME
        return msg

    # --- diagnostics and shutdown -----------------------------------------------------------

    def publish_diagnostics(self):
        status = DiagnosticStatus(name='needle_tracker: aurora',
                                  hardware_id=self.params['device'])
        frame = self.last_frame if self.connected else None
        tip = frame.coils[self.tip] if frame else None
        slowest, self.reply_time_max = self.reply_time_max, 0.0
        bad, self.bad_replies = self.bad_replies, 0
        if not self.connected:
            status.level, status.message = DiagnosticStatus.ERROR, f'not connected: {self.reason}'
        elif bad:
            status.level, status.message = DiagnosticStatus.WARN, \
                f'{bad} replies with a bad CRC dropped since the last report'
        elif slowest > SLOW_REPLY:
            status.level, status.message = DiagnosticStatus.WARN, \
                f'slow replies: up to {slowest:.3f} s from a poll to its reply'
        elif tip is None:
            status.level, status.message = DiagnosticStatus.WARN, 'connected, no frame yet'
        elif time.monotonic() - self.reply_at > STUCK_FRAME:
            status.level, status.message = DiagnosticStatus.WARN, \
                f'no reply for {time.monotonic() - self.reply_at:.2f} s'
        elif time.monotonic() - self.new_frame_at > STUCK_FRAME:
            status.level, status.message = DiagnosticStatus.WARN, (
                f'no new frame for {time.monotonic() - self.new_frame_at:.2f} s: the replies '
                f'repeat frame number {self.last_number}')
        elif not tip.visible:
            status.level, status.message = DiagnosticStatus.WARN, f'tip coil {tip.state}'
        elif self.registration is None:
            status.level, status.message = DiagnosticStatus.WARN, \
                'tracking, not registered: no needle_base samples'
        else:
            status.level, status.message = DiagnosticStatus.OK, 'tracking'
        values = {'connected': self.connected, 'reason': self.reason,
                  'link_pid': self.worker.pid,
                  'reply_format': self.params['reply_format'],
                  'registered': self.registration is not None, **self.counts,
                  'frame_clock_resets': self.clock.resets,
                  'frame_period': self.clock.period, 'last_frame_number': self.last_number,
                  'reply_time_max': slowest}
        for name, delays in (('publish_delay', self.publish_delays),
                             ('link_delay', self.link_delays)):
            if delays:
                p50, p99 = np.percentile(delays, [50, 99])
                values.update({f'{name}_p50': p50, f'{name}_p99': p99})
        if frame:
            values['system_status'] = ts.system_text(frame.system_status)
            for handle, coil in frame.coils.items():
                role = 'tip' if handle == self.tip else 'target'
                values[f'{role}_coil'] = coil.state
                values[f'{role}_port_status'] = ts.port_text(coil.port_status)
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        arr = DiagnosticArray(status=[status])
        arr.header.stamp = self.get_clock().now().to_msg()
        self.diag_pub.publish(arr)

    def on_shutdown(self):
        self.stop.set()
        with self.lock:
            if self.collection is not None:
                self.collection.done.set()      # a registration being taken ends now
        self.registrar_executor.shutdown(timeout_sec=1.0)
        self.registrar.destroy_node()
        self.joint_reader.destroy_node()
        with self.worker_lock:
            self.worker.stop()
        self.reader.join(timeout=2.0)


main = main_for(TrackerNode, NODE_NAME, SPEC, executor=EVENTS)
