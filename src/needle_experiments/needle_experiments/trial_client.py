"""The runner's ROS side: waits for the graph, sends a Steer goal, follows it."""
import time

from needle_steering_msgs.action import Steer
from needle_steering_msgs.msg import ControllerStatus, TipState, TrajectoryPoint
from rclpy.action import ActionClient

from needle_common import topics
from needle_common.conversions import point, vector3
from needle_common.qos import STREAM

from .background_node import BackgroundNode
from .record_node import NODE_NAME as RECORDER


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


class TrialClient(BackgroundNode):
    """The runner's node on the experiment's domain: latest tip state, the Steer client."""

    #: what a trial's bag must hold from the goal's start on (the recorder subscribes as topics appear)
    RECORDED = (topics.GROUND_TRUTH, topics.TRACKER_SAMPLE, topics.TIP_STATE, topics.NEEDLE_COMMAND,
                topics.CONTROLLER_STATUS)

    def __init__(self, domain_id):
        super().__init__('experiment_runner', domain_id)
        self.state = None
        self.controller = None      # (receive time, ControllerStatus)
        self.node.create_subscription(TipState, topics.TIP_STATE, self._on_state, STREAM)
        self.node.create_subscription(ControllerStatus, topics.CONTROLLER_STATUS, self._on_status, STREAM)
        self.client = ActionClient(self.node, Steer, topics.STEER_ACTION)

    def _on_state(self, msg):
        self.state = msg

    def _on_status(self, msg):
        self.controller = (time.monotonic(), msg)

    def _goal_active(self, max_age=0.5):
        """The controller reports a goal active (steering or holding), freshly."""
        if self.controller is None or time.monotonic() - self.controller[0] > max_age:
            return False
        return self.controller[1].state in (ControllerStatus.STATE_STEERING, ControllerStatus.STATE_HOLDING)

    def wait_ready(self, timeout=60.0, alive=lambda: True, recorded=()):
        """Until the estimator publishes valid states, the controller subscribes, its action server
        is up, and the recorder subscribes to every topic of ``recorded`` (a goal sent before that
        would be recorded without its start)."""
        end = time.monotonic() + timeout
        while time.monotonic() < end and alive():
            if (self.state is not None and self.state.valid and self._subscribed('needle_controller', topics.TIP_STATE)
                    and self.client.server_is_ready()
                    and all(self._subscribed(RECORDER, topic) for topic in recorded)):
                return
            time.sleep(0.05)
        raise TimeoutError('the graph did not come up (no valid tip state, no controller, or a topic of '
                           f'{list(recorded)} not recorded)')

    def _subscribed(self, node_name, topic):
        return any(i.node_name == node_name for i in self.node.get_subscriptions_info_by_topic(topic))

    def run(self, goal, on_feedback=None, timeout=300.0, attempts=20):
        """Send ``goal`` (Steer.Goal); return its result, or raise TimeoutError.

        A goal refused as NOT_READY (the controller has no fresh tip state yet, or
        the drives are not enabled: the graph is still coming up), or whose acceptance
        does not come within 5 s while the controller reports no goal active (the
        request was lost), is sent again, up to ``attempts`` times. Its acceptance late
        while the controller steers is waited for: sending again would preempt the goal
        the needle is already following.
        """
        feedback = (lambda fb: on_feedback(fb.feedback)) if on_feedback else None
        for attempt in range(attempts):
            future = self.client.send_goal_async(goal, feedback_callback=feedback)
            try:
                handle = self._wait(future, 5.0, 'goal acceptance')
            except TimeoutError:
                # the first request after discovery can lose its reply while the server's reply
                # path is still being matched
                if self._goal_active():
                    handle = self._wait(future, timeout, 'goal acceptance')
                elif attempt == attempts - 1:
                    raise
                else:
                    continue
            if not handle.accepted:
                raise RuntimeError('the controller rejected the goal')
            result = self._wait(handle.get_result_async(), timeout, 'the goal result').result
            if result.reason_code != Steer.Result.REASON_NOT_READY:
                return result
            time.sleep(0.5)
        return result

    @staticmethod
    def _wait(future, timeout, what):
        end = time.monotonic() + timeout
        while not future.done():
            if time.monotonic() > end:
                raise TimeoutError(f'no {what} within {timeout} s')
            time.sleep(0.02)
        return future.result()
