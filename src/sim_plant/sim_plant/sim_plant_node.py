"""
ROS node of the simulated rig: CAN drives, true needle, an NDI Aurora on a pty, target coil.

Hosts a python-can-remote server on 127.0.0.1 serving a virtual CAN channel
on which two simulated CiA 402 drives sit; the driver process connects to it
exactly as it would open socketcan on the rig. A runner thread advances the
drives in real time; their shaft motion drives the true tip (model (1), true
curvature unknown to the graph). Tracker frames are measured on the true
pose and, after the tracker's latency, handed to an NDI Aurora emulator
served on a pty (``aurora.device`` links to it): the tip coil, and the target
coil of the same frame when it is enabled, as the Aurora reports them in its
field generator's frame. The tracker node reads that device as it reads a
real Aurora's serial port. Ground truth goes to /sim_plant/ground_truth
(evaluation only: no node of the graph subscribes), and the true tip on ``tf``
as its own frame ``needle_tip_true`` in ``needle_base`` (beside the estimated
``needle_tip``, never in its place), stamped as the ground truth. The plant runs in real
time on the wall clock, as the hardware it stands for does; its ground truth
is stamped on the node clock (``needle_common.node_clock``), as the graph's
stamps are. With ``can.trace`` set,
every frame on the bus goes to that file with the time it was sent
(python-can's Logger; ``.log`` is candump's format), as ``candump -l``
records a rig's bus; the file is complete once the node stops.
"""
from dataclasses import fields
import threading
import time

import can
from geometry_msgs.msg import PointStamped
from needle_common import topics
from needle_common.conversions import point, pose, sec_to_stamp, transform_stamped
from needle_common.node_clock import on_node_clock
from needle_common.node_main import EVENTS, main_for
from needle_common.qos import STREAM, TF
from needle_common.ros_params import declare
from needle_model.needle_truth import NeedleDisturbances
from needle_steering_msgs.msg import TipState
from needle_steering_msgs.srv import InjectAuroraFault
import numpy as np
from rclpy.node import Node
from robot_driver.can_bus import open_bus
from robot_driver.scaling import AxisScaling
from std_srvs.srv import Trigger
from tf2_msgs.msg import TFMessage

from . import aurora_setup
from .aurora_pty import AuroraPty
from .aurora_tracker import TrackerModel
from .can_server import serve, url
from .drive_runner import DriveRunner
from .parameters import SPEC
from .sim_drive import EMCY_GENERIC, SimDrive
from .sim_rig import SimRig, TargetCoil
from .tissue_motion import TargetMotion

NODE_NAME = 'sim_plant'


class SimPlantNode(Node):
    """sim_plant: the rig the driver and the estimator talk to, in simulation."""

    def __init__(self):
        super().__init__(NODE_NAME)
        p = self.params = declare(self, SPEC)
        target = None
        if p['target.enabled']:
            target = TargetCoil(np.array(p['target.position']),
                                TargetMotion(tuple(p['target.displacement']), p['target.start'],
                                             p['target.duration']))
        self.rig = SimRig(
            p['true_curvature'],
            TrackerModel(rate=p['tracker.rate'], position_noise=p['tracker.position_noise'],
                         tangent_noise=p['tracker.tangent_noise'], latency=p['tracker.latency'],
                         dropout_probability=p['tracker.dropout_probability'],
                         dropout_duration=p['tracker.dropout_duration'],
                         outlier_probability=p['tracker.outlier_probability'],
                         outlier_magnitude=p['tracker.outlier_magnitude'], seed=p['tracker.seed']),
            NeedleDisturbances(**{f.name: p[f'disturbance.{f.name}']
                                  for f in fields(NeedleDisturbances)}),
            target, silence=(p['tracker.silent_from'], p['tracker.silent_for']))
        self.field_generator = aurora_setup.field_generator(p)
        self.aurora = AuroraPty(aurora_setup.emulator(p), link_path=p['aurora.device'])
        self.aurora_fault_done = False
        self.truth_pub = self.create_publisher(TipState, topics.GROUND_TRUTH, STREAM)
        self.target_truth_pub = self.create_publisher(PointStamped, topics.TARGET_TRUTH, STREAM)
        self.tf_pub = self.create_publisher(TFMessage, topics.TF, TF)
        self.lock = threading.Lock()
        self.fault_done = False

        self.server = serve(p['can.port'], p['can.channel'])
        channel, bitrate = p['can.channel'], p['can.bitrate']
        self.trace = None
        if p['can.trace']:      # before the drives boot: their boot-up frames are traced too
            self.trace = can.Notifier(open_bus('virtual', channel, bitrate),
                                      [can.Logger(p['can.trace'])],
                                      timeout=0.1)
        self.drives = {
            'insertion': SimDrive(open_bus('virtual', channel, bitrate), p['insertion.node_id'],
                                  AxisScaling.lead_screw(p['insertion.pitch'],
                                                         p['insertion.counts_per_rev'],
                                                         p['insertion.gear_ratio']),
                                  lag=p['insertion.lag']),
            'rotation': SimDrive(open_bus('virtual', channel, bitrate), p['rotation.node_id'],
                                 AxisScaling.rotary(p['rotation.counts_per_rev'],
                                                    p['rotation.gear_ratio']),
                                 lag=p['rotation.lag']),
        }
        self.runner = DriveRunner(list(self.drives.values()), period=p['step_period'],
                                  on_step=self.on_step)
        self.create_service(Trigger, '~/inject_fault', self.on_inject_fault)
        self.create_service(InjectAuroraFault, '~/inject_tracker_fault',
                            self.on_inject_tracker_fault)
        self.create_timer(1.0 / p['ground_truth_rate'], self.publish_truth)
        self.runner.start()
        self.get_logger().info(f"CAN server on {url(p['can.port'])} (virtual channel {channel}); "
                               f"true curvature {p['true_curvature']:.4f} 1/m; Aurora on "
                               f'{self.aurora.path}'
                               + (f" (link {p['aurora.device']})" if p['aurora.device'] else ''))

    def on_step(self, dt, velocities):
        """Runner thread: integrate the tip over the drives' sub-steps, publish due samples."""
        now = time.time()
        v_ins, v_rot = velocities
        with self.lock:
            self.rig.step(now - dt, dt / len(v_ins), v_ins, v_rot)
            released = self.rig.released(now)
            start = self.rig.insertion_start
        for s in released:
            self.to_aurora(s)
        p = self.params
        since = None if start is None else now - start
        if since is not None and 0 <= p['fault.at_time'] <= since and not self.fault_done:
            self.inject_fault()
        if (since is not None and 0 <= p['aurora.fault.at_time'] <= since
                and not self.aurora_fault_done):
            self.inject_tracker_fault()

    def to_aurora(self, s):
        """Hand the frame of sample ``s`` (needle_base) to the Aurora: tip coil and target coil."""
        p = self.params
        readings = {p['aurora.tip_handle']: self.field_generator.sample_reading(s)}
        if self.rig.target is not None:
            readings[p['aurora.target_handle']] = self.field_generator.reading(
                self.rig.target_sample(s), p['aurora.target_axis'], s.visible, s.rms_error)
        self.aurora.emulator.set_frame(s.frame_number, s.stamp, readings)

    def publish_truth(self):
        now = time.time()
        stamp = on_node_clock(self.get_clock(), now)
        if stamp is None:
            return
        with self.lock:
            n = self.rig.needle
            msg = TipState(pose=pose(n.rotation, n.position), insertion_depth=n.depth,
                           theta=n.base_angle,
                           curvature=n.curvature(), valid=True)
            target = self.rig.target_position(now)
        msg.header.stamp = sec_to_stamp(stamp)
        msg.header.frame_id = topics.BASE_FRAME
        self.truth_pub.publish(msg)
        self.tf_pub.publish(TFMessage(
            transforms=[transform_stamped(msg.header, topics.TRUE_TIP_FRAME, msg.pose)]))
        if target is not None:
            t = PointStamped(point=point(target))
            t.header = msg.header
            self.target_truth_pub.publish(t)

    def inject_fault(self):
        """Apply the configured fault (fault.axis, fault.kind) to its drive."""
        p = self.params
        drive, kind = self.drives[p['fault.axis']], p['fault.kind']
        self.fault_done = True
        if kind == 'emcy':
            drive.inject_fault(EMCY_GENERIC)
        elif kind == 'following_error':
            drive.set_blocked(True)
        elif kind == 'silent':
            drive.set_silent(True)
        elif kind == 'drop_rpdo':
            drive.drop_rpdos(p['fault.duration'])
        elif kind == 'slow_sdo':
            drive.set_sdo_delay(p['fault.sdo_delay'])
        elif kind == 'mode_change':
            drive.set_mode(p['fault.mode'])
        self.get_logger().warn(f"fault injected: {kind} on the {p['fault.axis']} drive")
        return kind != 'none'

    def inject_tracker_fault(self):
        """Apply the configured Aurora fault (aurora.fault.*) on the wire."""
        self.aurora_fault_done = True
        fault = aurora_setup.fault(self.params)
        if fault is None:
            return False
        self.aurora.inject(fault)
        self.get_logger().warn(f'Aurora fault injected: {fault.kind} for {fault.duration:g} s')
        return True

    def on_inject_tracker_fault(self, request, response):
        """~/inject_tracker_fault: the requested Aurora fault, at once."""
        try:
            fault = aurora_setup.make_fault(self.params, request.kind, request.duration,
                                            request.coil or 'both', request.crc_fraction,
                                            request.delay, request.same_data)
        except ValueError as exc:
            response.success, response.message = False, f'Aurora fault refused: {exc}'
            self.get_logger().error(response.message)
            return response
        self.aurora.inject(fault)
        response.success = True
        response.message = f'Aurora fault injected: {fault.kind} for {fault.duration:g} s'
        self.get_logger().warn(response.message)
        return response

    def on_inject_fault(self, request, response):
        response.success = self.inject_fault()
        response.message = f"{self.params['fault.kind']} on {self.params['fault.axis']}"
        return response

    def on_shutdown(self):
        self.runner.stop()
        self.aurora.stop()
        for d in self.drives.values():
            d.close()
        self.server.shutdown()
        self.server.server_close()
        if self.trace is not None:
            self.trace.stop()            # closes the file
            self.trace.bus.shutdown()


main = main_for(SimPlantNode, NODE_NAME, SPEC, executor=EVENTS)
