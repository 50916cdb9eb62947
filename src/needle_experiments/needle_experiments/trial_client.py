"""The runner's ROS side: waits for the graph, sends a Steer goal, follows it."""
import threading
import time

import rclpy
from needle_steering_msgs.action import Steer
from needle_steering_msgs.msg import TipState, TrajectoryPoint
from rclpy.action import ActionClient
from rclpy.executors import SingleThreadedExecutor

from needle_common import topics
from needle_common.conversions import point, vector3
from needle_common.qos import STREAM


def goal_message(goal) -> Steer.Goal:
    """The Steer goal of an experiment goal (experiment_config.Goal)."""
    msg = Steer.Goal()
    if goal.trajectory is not None:
        tr = goal.trajectory
        msg.mode = Steer.Goal.MODE_TRAJECTORY
        for t in tr.times():
            pt = TrajectoryPoint(position=point(tr.position(t)), velocity=vector3(tr.velocity(t)))
            pt.time_from_start.sec = int(t)
            pt.time_from_start.nanosec = int(round((t - int(t)) * 1e9))
            msg.trajectory.append(pt)
        msg.target = point(tr.position(tr.duration))
    else:
        msg.mode = Steer.Goal.MODE_MOVING_POINT if goal.moving else Steer.Goal.MODE_POINT
        msg.target = point(goal.target)
    return msg


class TrialClient:
    """An rclpy node in its own context on the experiment's domain."""

    def __init__(self, domain_id):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node('experiment_runner', context=self.context)
        self.state = None
        self.node.create_subscription(TipState, topics.TIP_STATE, self._on_state, STREAM)
        self.client = ActionClient(self.node, Steer, topics.STEER_ACTION)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        while self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:   # the context closed while waiting
                break

    def _on_state(self, msg):
        self.state = msg

    def wait_ready(self, timeout=60.0, alive=lambda: True):
        """Until the estimator publishes a valid state and the action server is up."""
        end = time.monotonic() + timeout
        while time.monotonic() < end and alive():
            if self.state is not None and self.state.valid and self.client.server_is_ready():
                return
            time.sleep(0.05)
        raise TimeoutError('the graph did not come up (no valid tip state or no /controller/steer server)')

    def run(self, goal, on_feedback=None, timeout=300.0):
        """Send ``goal`` (Steer.Goal); return its result, or raise TimeoutError."""
        feedback = (lambda fb: on_feedback(fb.feedback)) if on_feedback else None
        sent = self.client.send_goal_async(goal, feedback_callback=feedback)
        handle = self._wait(sent, 10.0, 'goal acceptance')
        if not handle.accepted:
            raise RuntimeError('the controller rejected the goal')
        return self._wait(handle.get_result_async(), timeout, 'the goal result').result

    @staticmethod
    def _wait(future, timeout, what):
        end = time.monotonic() + timeout
        while not future.done():
            if time.monotonic() > end:
                raise TimeoutError(f'no {what} within {timeout} s')
            time.sleep(0.02)
        return future.result()

    def close(self):
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self.thread.join(2)
