"""
The readiness checks of the graph description, observed on the graph itself.

:class:`Readiness` is an rclpy node in its own context, spun by a background
thread, that keeps the latest DriverStatus and TipState and asks the ROS graph
who publishes and subscribes; :meth:`Readiness.check` evaluates one check of
``description.READY_CHECKS`` and says what it still waits for. It observes the
graph of one namespace: its names resolve there, as the nodes' do.
"""

import threading
import time

from needle_common import topics
from needle_common.qos import SENSOR, STREAM
from needle_steering_msgs.action import Steer
from needle_steering_msgs.msg import DriverStatus, TipState, TrackerSample
import rclpy
from rclpy.action import ActionClient
from rclpy.executors import SingleThreadedExecutor

#: What the controller must subscribe to, each topic with a publisher, before it steers.
CONTROLLER_INPUTS = (topics.TIP_STATE, topics.JOINT_STATES, topics.DRIVER_STATUS)


def can_server_listening(port: int) -> bool:
    """Tell whether the sim plant's CAN server accepts connections on 127.0.0.1:``port``."""
    from sim_plant.can_server import listening

    return listening(port)


class Readiness:
    """Observes the graph in ``namespace`` on ``domain_id`` for the description's checks."""

    def __init__(self, domain_id: int, namespace: str = '/', name: str = 'graph_readiness'):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context, namespace=namespace)
        self.driver = None
        self.tip = None
        self.node.create_subscription(DriverStatus, topics.DRIVER_STATUS, self._on_driver, STREAM)
        self.node.create_subscription(TipState, topics.TIP_STATE, self._on_tip, STREAM)
        self.raw_sample = None
        self.node.create_subscription(TrackerSample, topics.TRACKER_RAW_SAMPLE, self._on_raw,
                                      SENSOR)
        self.steer = ActionClient(self.node, Steer, topics.STEER_ACTION)
        self._executor = SingleThreadedExecutor(context=self.context)
        self._executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _on_driver(self, msg):
        self.driver = msg

    def _on_tip(self, msg):
        self.tip = msg

    def _on_raw(self, msg):
        self.raw_sample = msg

    def _spin(self):
        while self.context.ok():
            try:
                self._executor.spin_once(timeout_sec=0.05)
            except Exception:  # the context closed while waiting
                break

    def subscribes(self, node_name: str, topic: str) -> bool:
        """``node_name`` has a subscription on ``topic``."""
        return any(
            i.node_name == node_name for i in self.node.get_subscriptions_info_by_topic(topic)
        )

    def published(self, topic: str) -> bool:
        """``topic`` has a publisher."""
        return bool(self.node.get_publishers_info_by_topic(topic))

    def check(self, name: str, params: dict) -> str:
        """Return '' when check ``name`` holds for a node with ``params``, else what it awaits."""
        if name == 'can_server':
            port = params['can']['port']
            return '' if can_server_listening(port) else f'CAN server on 127.0.0.1:{port}'
        if name == 'motion_enabled':
            if self.driver is None:
                return f'a DriverStatus on {topics.DRIVER_STATUS}'
            return '' if self.driver.motion_enabled else f'drives enabled ({self.driver.reason})'
        if name == 'tip_state_valid':
            if self.tip is None:
                return f'a TipState on {topics.TIP_STATE}'
            return '' if self.tip.valid else 'a valid tip state (tracker samples fused)'
        if name == 'tracker_sampling':
            return '' if self.raw_sample is not None else \
                f'a TrackerSample on {topics.TRACKER_RAW_SAMPLE} (the Aurora link up)'
        if name == 'estimator_listening':
            for topic in (topics.TRACKER_SAMPLE, topics.JOINT_STATES):
                if not (self.subscribes('needle_estimator', topic) and self.published(topic)):
                    return f'the estimator subscribed to {topic}, with a publisher'
            return ''
        if name == 'controller_matched':
            if not self.steer.server_is_ready():
                return f'the Steer action server {topics.STEER_ACTION}'
            for topic in CONTROLLER_INPUTS:
                if not (self.subscribes('needle_controller', topic) and self.published(topic)):
                    return f'the controller subscribed to {topic}, with a publisher'
            if not self.subscribes('robot_driver', topics.NEEDLE_COMMAND):
                return f'the driver subscribed to {topics.NEEDLE_COMMAND}'
            return ''
        if name == 'markers_advertised':
            return '' if self.published(topics.MARKERS) else f'a publisher on {topics.MARKERS}'
        raise KeyError(f'no readiness check {name!r}')

    def wait(self, name: str, params: dict, timeout: float, alive=lambda: True) -> None:
        """
        Wait until check ``name`` holds.

        Raises TimeoutError naming what it waits for, or RuntimeError
        when ``alive()`` turns false (a node died).
        """
        end = time.monotonic() + timeout
        while True:
            missing = self.check(name, params)
            if not missing:
                return
            if not alive():
                raise RuntimeError(f'a node exited while waiting for {missing}')
            if time.monotonic() > end:
                raise TimeoutError(f'not ready after {timeout:g} s: waiting for {missing}')
            time.sleep(0.02)

    def close(self):
        """Leave the domain."""
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self._thread.join(2)
