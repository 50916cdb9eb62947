"""
ROS node of the tip state estimator (Sec. IX-A): TipFilter wired to topics.

Subscribes to tracker samples, joint states and commands; publishes the full
tip state with its covariance at once after each tracker sample (the latency
path to the controller) and at ``rate`` between samples, predicting to the
present on a copy of the filter (the filter's own time only advances with
samples, so late samples are not dropped); diagnostics at 1 Hz; a reset
service.  Sample stamps are judged against the node clock.  A state is valid
only with a sample fused within ``max_prediction_time`` and a joint state
within ``max_joint_age``, and not while the filter reacquires after a run of
rejected samples: a graph whose DDS discovery is not complete, or whose driver
stalled, must not steer on motion it cannot see.  ``insertion_depth`` and
``theta`` are the drives' joints at the state's stamp (while joint states are
late, extrapolated with the latest one's velocity), so that a restart of this
node or a re-initialisation of its filter changes neither.
Target coil samples (``/tracker/target``) go through TargetFilter; each fused
one publishes the filtered target on ``/controller/target``.
Each tip state with a pose (the filter initialised) also goes on ``tf`` as the
frame ``needle_tip`` in ``needle_base``, stamped as the state: a tf2 listener or
a viewer sees the estimate at the tip state's rate (its validity is the tip
state's to tell).
"""

import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped
from needle_common import topics
from needle_common.conversions import (
    point, pose, sec_to_stamp, stamp_to_sec, transform_stamped, xyz)
from needle_common.node_main import EVENTS, main_for
from needle_common.qos import COMMAND, SENSOR, STREAM, TF
from needle_common.ros_params import declare
from needle_model.so3 import rot_z
from needle_steering_msgs.msg import NeedleCommand, TipState, TrackerSample
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from tf2_msgs.msg import TFMessage

from . import measurement
from .error_state import POSE
from .noise import ProcessNoise, TrackerNoise
from .parameters import SPEC
from .target_filter import TargetFilter
from .tip_filter import SampleOutcome, TipFilter

NODE_NAME = 'needle_estimator'


class EstimatorNode(Node):
    """needle_estimator: TrackerSample + JointState + NeedleCommand -> TipState."""

    def __init__(self):
        super().__init__(NODE_NAME)
        p = self.params = declare(self, SPEC)
        self.filter = TipFilter(
            p['curvature'],
            process_noise=ProcessNoise(p['insertion_slip'], p['insertion_angle'],
                                       p['rotation_angle'],
                                       p['time_position'], p['time_angle'],
                                       p['windup_angle'], p['curvature_walk']),
            tracker_noise=TrackerNoise(p['position_noise'], p['tangent_noise']),
            gate_probability=p['gate_probability'], feedback_timeout=p['feedback_timeout'],
            initial_rotation=rot_z(p['initial_roll']), initial_roll_sigma=p['initial_roll_sigma'],
            command_horizon=p['max_prediction_time'], future_tolerance=p['future_tolerance'],
            max_sample_age=p['max_sample_age'],
            max_consecutive_rejections=p['max_consecutive_rejections'],
            reinit_samples=p['reinit_samples'], reinit_span=p['reinit_span'],
            windup_at_100mm=p['windup_at_100mm'], windup_slip_ratio=p['windup_slip_ratio'],
            windup_limit_sigma=p['windup_limit_sigma'], curvature_sigma=p['curvature_sigma'])
        self.target = TargetFilter(p['position_noise'], p['target_acceleration_noise'],
                                   gate_probability=p['gate_probability'],
                                   max_consecutive_rejections=p['max_consecutive_rejections'],
                                   timeout=p['target_timeout'])
        self.joint_states_dropped = 0
        self.pub = self.create_publisher(TipState, topics.TIP_STATE, STREAM)
        self.target_pub = self.create_publisher(PointStamped, topics.CONTROLLER_TARGET, STREAM)
        self.tf_pub = self.create_publisher(TFMessage, topics.TF, TF)
        self.diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, STREAM)
        self.create_subscription(TrackerSample, topics.TRACKER_SAMPLE, self.on_sample, SENSOR)
        self.create_subscription(JointState, topics.JOINT_STATES, self.on_joints, STREAM)
        self.create_subscription(NeedleCommand, topics.NEEDLE_COMMAND, self.on_command, COMMAND)
        self.create_subscription(PointStamped, topics.TRACKER_TARGET, self.on_target, SENSOR)
        self.create_service(Trigger, '~/reset', self.on_reset)
        self.create_timer(1.0 / p['rate'], self.publish_prediction)
        self.create_timer(1.0, self.publish_diagnostics)

    def now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def on_joints(self, msg: JointState):
        """
        Feed a joint state into the joint motion, unless it is unusable.

        Unusable: malformed, not finite or stamped ahead of the node clock (one such state would
        stand as the latest and hide every real one after it).
        """
        log, names = self.get_logger(), list(msg.name)
        try:
            i, r = names.index(topics.INSERTION_JOINT), names.index(topics.ROTATION_JOINT)
            position = (float(msg.position[i]), float(msg.position[r]))
        except (ValueError, IndexError):
            log.error(f'joint state without {topics.INSERTION_JOINT}/{topics.ROTATION_JOINT} '
                      f'positions: names {names}, {len(msg.position)} positions',
                      throttle_duration_sec=5.0)
            return
        vel = ((msg.velocity[i], msg.velocity[r]) if len(msg.velocity) == len(names)
               else (None, None))
        stamp, now = stamp_to_sec(msg.header.stamp), self.now()
        values = position + tuple(v for v in vel if v is not None)
        if not all(map(math.isfinite, values)) or stamp - now > self.params['future_tolerance']:
            self.joint_states_dropped += 1
            log.warning(f'joint state dropped: stamped {stamp - now:+.3f} s from the node clock, '
                        f'values {values}; {self.joint_states_dropped} dropped so far',
                        throttle_duration_sec=1.0)
            return
        self.filter.motion.add_joint_state(stamp, *position, *vel)

    def on_command(self, msg: NeedleCommand):
        self.filter.motion.set_command(msg.u1, msg.u2)

    def on_sample(self, msg: TrackerSample):
        sample = measurement.TrackerSample(stamp_to_sec(msg.header.stamp), xyz(msg.position),
                                           xyz(msg.tangent), msg.visible)
        now = self.now()
        outcome = self.filter.update(sample, now)
        if outcome in (SampleOutcome.FUSED, SampleOutcome.INITIALISED,
                       SampleOutcome.REINITIALISED):
            self.publish_prediction()
        if outcome is SampleOutcome.FUSED:
            return
        log, d = self.get_logger(), self.filter.diagnostics
        if outcome in (SampleOutcome.FUTURE, SampleOutcome.EXPIRED):
            log.warning(f'sample stamped {sample.stamp - now:+.3f} s from the node clock dropped '
                        f"(future_tolerance {self.params['future_tolerance']:g} s, max_sample_age "
                        f"{self.params['max_sample_age']:g} s); {d.future} future, {d.expired} "
                        'expired so far', throttle_duration_sec=1.0)
        elif outcome is SampleOutcome.REINITIALISED:
            log.warning(f'tip filter re-initialised: {self.filter.last_reinitialisation}')
        elif outcome is SampleOutcome.REJECTED and \
                d.consecutive_rejections == self.params['max_consecutive_rejections']:
            log.warning(f'{d.consecutive_rejections} samples rejected in a row: tip state invalid '
                        'until a sample gates again or agreeing samples re-initialise the filter')

    def on_target(self, msg: PointStamped):
        outcome = self.target.update(stamp_to_sec(msg.header.stamp), xyz(msg.point))
        if outcome in (SampleOutcome.FUSED, SampleOutcome.INITIALISED):
            out = PointStamped(point=point(self.target.position))
            out.header = msg.header
            self.target_pub.publish(out)

    def publish_prediction(self):
        now = self.now()
        msg = TipState()
        msg.header.stamp = sec_to_stamp(now)
        msg.header.frame_id = topics.BASE_FRAME
        msg.curvature = float(self.filter.curvature)         # the estimate, with the state on
        joints = self.filter.motion.joint_position(now, self.params['max_joint_age'])
        if joints is not None:
            msg.insertion_depth, msg.theta = float(joints[0]), float(joints[1])
        if self.filter.initialised:
            f = self.filter.predicted(now)
            msg.pose = pose(f.rotation, f.position)
            msg.covariance = f.covariance()[POSE, POSE].ravel()    # float64[36], row-major
            msg.measurement_age = float(now - f.diagnostics.last_fused_stamp)
            horizon = self.params['max_prediction_time']
            msg.valid = (-self.params['future_tolerance'] <= msg.measurement_age <= horizon
                         and f.motion.feedback_age(now) <= self.params['max_joint_age']
                         and not f.reacquiring)
        self.pub.publish(msg)
        if self.filter.initialised:
            self.tf_pub.publish(TFMessage(
                transforms=[transform_stamped(msg.header, topics.TIP_FRAME, msg.pose)]))

    def publish_diagnostics(self):
        f, d = self.filter, self.filter.diagnostics
        status = DiagnosticStatus(name='needle_estimator: tip filter', hardware_id='tracker')
        age = self.now() - d.last_fused_stamp if f.initialised else float('inf')
        if not f.initialised:
            status.level, status.message = DiagnosticStatus.WARN, \
                'waiting for a usable tracker sample'
        elif not f.motion.has_feedback:
            status.level, status.message = DiagnosticStatus.WARN, 'waiting for joint states'
        elif f.motion.feedback_age(self.now()) > self.params['max_joint_age']:
            status.level, status.message = DiagnosticStatus.WARN, 'joint states stale'
        elif f.reacquiring:
            status.level, status.message = DiagnosticStatus.WARN, \
                f'reacquiring: {d.consecutive_rejections} samples rejected in a row'
        elif age > self.params['max_prediction_time']:
            status.level, status.message = DiagnosticStatus.WARN, \
                f'no sample fused for {age:.3f} s'
        else:
            status.level, status.message = DiagnosticStatus.OK, 'tracking'
        values = {'fused': d.fused, 'rejected': d.rejected, 'skipped': d.skipped,
                  'dropped': d.dropped,
                  'future': d.future, 'expired': d.expired, 'replays': d.replays,
                  'joint_states_dropped': self.joint_states_dropped,
                  'reinitialisations': d.reinitialisations,
                  'target_restarts': self.target.restarts,
                  'nis': d.nis, 'curvature': f.curvature, 'windup': f.windup,
                  'innovation': ' '.join(f'{v:.3e}' for v in d.innovation),
                  'time_since_sample': age}
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        arr = DiagnosticArray(status=[status])
        arr.header.stamp = self.get_clock().now().to_msg()
        self.diag_pub.publish(arr)

    def on_reset(self, request, response):
        self.filter.initial_rotation = rot_z(self.params['initial_roll'])
        self.filter.reset()
        response.success, response.message = \
            True, 'tip filter reset; the next usable sample initialises'
        return response


main = main_for(EstimatorNode, NODE_NAME, SPEC, executor=EVENTS)
