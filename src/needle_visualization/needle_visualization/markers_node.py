"""
ROS node of the markers: what the graph knows of an insertion, drawn in needle_base.

Subscribes to the tip states (the path of the valid ones, and the curvature k
of the torus (6)), the controller's status (the bound (14), ``beta``), the
latest goal's target (``controller/goal_target``, transient local) and the
registration (a new one redefines needle_base: the path starts again).
Publishes ``visualization/markers`` (visualization_msgs/MarkerArray, frame
needle_base) at ``rate``; the torus goes with it every ``torus_period`` and
when k changes (``scene.scene``). Nothing on the latency path reads it.
"""
import math

from geometry_msgs.msg import PointStamped
from needle_common import topics
from needle_common.conversions import xyz
from needle_common.node_main import EVENTS, main_for
from needle_common.qos import LATCHED, STREAM
from needle_common.ros_params import declare
from needle_steering_msgs.msg import ControllerStatus, Registration, TipState
from rclpy.node import Node
from std_msgs.msg import Header
from visualization_msgs.msg import MarkerArray

from .parameters import SPEC
from .scene import PathTrace, scene

NODE_NAME = 'needle_visualization'


class MarkersNode(Node):
    """needle_visualization: TipState + ControllerStatus + goal target -> MarkerArray."""

    def __init__(self):
        super().__init__(NODE_NAME)
        p = self.params = declare(self, SPEC)
        self.path = PathTrace(p['path_spacing'], p['path_max_points'])
        self.target = None
        self.beta = math.nan
        self.curvature = None
        self.registration_stamp = None
        self.torus_sent = None          # (curvature, node time [s]) of the last torus sent
        self.pub = self.create_publisher(MarkerArray, topics.MARKERS, STREAM)
        self.create_subscription(TipState, topics.TIP_STATE, self.on_tip_state, STREAM)
        self.create_subscription(ControllerStatus, topics.CONTROLLER_STATUS, self.on_status,
                                 STREAM)
        self.create_subscription(PointStamped, topics.GOAL_TARGET, self.on_target, LATCHED)
        self.create_subscription(Registration, topics.TRACKER_REGISTRATION,
                                 self.on_registration, LATCHED)
        self.create_timer(1.0 / p['rate'], self.publish)

    def on_tip_state(self, msg: TipState):
        if msg.curvature > 0:
            self.curvature = msg.curvature
        if msg.valid:
            self.path.add(xyz(msg.pose.position))

    def on_status(self, msg: ControllerStatus):
        self.beta = msg.beta

    def on_target(self, msg: PointStamped):
        if msg.header.frame_id in ('', topics.BASE_FRAME):
            self.target = xyz(msg.point)

    def on_registration(self, msg: Registration):
        stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec)
        if stamp != self.registration_stamp:
            self.registration_stamp = stamp
            self.path.clear()

    def publish(self):
        now = self.get_clock().now()
        t = now.nanoseconds * 1e-9
        k = self.curvature
        sent = self.torus_sent
        torus = k is not None and (sent is None or sent[0] != k
                                   or t - sent[1] >= self.params['torus_period'])
        if torus:
            self.torus_sent = (k, t)
        header = Header(stamp=now.to_msg(), frame_id=topics.BASE_FRAME)
        self.pub.publish(scene(header, self.path.points, self.target, self.beta,
                               k if torus else None))


main = main_for(MarkersNode, NODE_NAME, SPEC, executor=EVENTS)
