"""The runner's ROS side: waits for the graph, registers, sends a Steer goal, follows, cancels."""
import math
import time
import uuid

from action_msgs.msg import GoalStatus
from needle_bag_tools.record_node import NODE_NAME as RECORDER
from needle_common import topics
from needle_common.conversions import point, stamp_to_sec, vector3
from needle_common.qos import STREAM
from needle_steering_msgs.action import Steer
from needle_steering_msgs.msg import ControllerStatus, TipState, TrajectoryPoint
from rclpy.action import ActionClient
from rclpy.action.client import ClientGoalHandle
from std_srvs.srv import Trigger
from unique_identifier_msgs.msg import UUID

from .background_node import BackgroundNode, wait_future


def goal_message(goal) -> Steer.Goal:
    """Return the Steer goal of an experiment goal (experiment_config.Goal)."""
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
    """The runner's node on the experiment's domain and namespace: tip state, Steer client."""

    #: what a trial's bag must hold from the goal's start on (the recorder subscribes as topics
    #: appear)
    RECORDED = (topics.GROUND_TRUTH, topics.TRACKER_SAMPLE, topics.TIP_STATE,
                topics.NEEDLE_COMMAND,
                topics.CONTROLLER_STATUS, topics.TF, topics.TF_STATIC, topics.MARKERS)

    def __init__(self, domain_id, name='experiment_runner', namespace='/', use_sim_time=False):
        super().__init__(name, domain_id, namespace, use_sim_time)
        self.state = None
        self.controller = None      # (receive time, ControllerStatus)
        self._sent = None               # the send-goal future of the latest goal
        self._followed = None           # its handle when followed by id (acceptance lost)
        self.status = None              # GoalStatus of the latest result
        self.node.create_subscription(TipState, topics.TIP_STATE, self._on_state, STREAM)
        self.node.create_subscription(ControllerStatus, topics.CONTROLLER_STATUS, self._on_status,
                                      STREAM)
        self.client = ActionClient(self.node, Steer, topics.STEER_ACTION)

    def _on_state(self, msg):
        self.state = msg

    def _on_status(self, msg):
        self.controller = (time.monotonic(), msg)

    def _goal_active(self, max_age=0.5):
        """Tell whether the controller reports a goal active (steering or holding), freshly."""
        if self.controller is None or time.monotonic() - self.controller[0] > max_age:
            return False
        return self.controller[1].state in (ControllerStatus.STATE_STEERING,
                                            ControllerStatus.STATE_HOLDING)

    def wait_ready(self, timeout=60.0, alive=lambda: True, recorded=(), after=-math.inf):
        """
        Wait until the graph can take a goal; raise TimeoutError after ``timeout`` s.

        That is: the estimator publishes valid states (stamped after ``after`` [s]), the
        controller subscribes, its action server is up, and the recorder subscribes to every
        topic of ``recorded`` (a goal sent before that would be recorded without its start).
        """
        end = time.monotonic() + timeout
        while time.monotonic() < end and alive():
            state = self.state
            if (state is not None and state.valid and stamp_to_sec(state.header.stamp) > after
                    and self._subscribed('needle_controller', topics.TIP_STATE)
                    and self.client.server_is_ready()
                    and all(self._subscribed(RECORDER, topic) for topic in recorded)):
                return
            time.sleep(0.05)
        raise TimeoutError('the graph did not come up (no valid tip state, no controller, or a '
                           f'topic of {list(recorded)} not recorded)')

    def published(self, names):
        """Return the topics of ``names`` that have a publisher now."""
        return tuple(t for t in names if self.node.get_publishers_info_by_topic(t))

    def _subscribed(self, node_name, topic):
        return any(i.node_name == node_name
                   for i in self.node.get_subscriptions_info_by_topic(topic))

    def run(self, goal, on_feedback=None, timeout=300.0, attempts=20):
        """
        Send ``goal`` (Steer.Goal); return its result, or raise TimeoutError.

        A goal refused as NOT_READY (the controller has no fresh tip state yet, or
        the drives are not enabled: the graph is still coming up), or whose acceptance
        does not come within 5 s while the controller reports no goal active (the
        request was lost), is sent again, up to ``attempts`` times. A goal the controller
        steers whose acceptance did not come is followed by its goal id: sending it again
        would preempt the goal the needle is already following.
        """
        feedback = (lambda fb: on_feedback(fb.feedback)) if on_feedback else None
        for attempt in range(attempts):
            goal_id = UUID(uuid=list(uuid.uuid4().bytes))
            future = self.in_spin_thread(lambda: self.client.send_goal_async(
                goal, feedback_callback=feedback, goal_uuid=goal_id))
            try:
                self._sent, self._followed = future, None
                handle = self._wait(future, 5.0, 'goal acceptance')
            except TimeoutError:
                # the first request after discovery can lose its reply while the server's reply
                # path is still being matched; the controller steering took the goal: it is
                # followed by its id (feedback, result), never sent again
                if self._goal_active():
                    handle = self._followed = ClientGoalHandle(
                        self.client, goal_id, Steer.Impl.SendGoalService.Response(accepted=True))
                elif attempt == attempts - 1:
                    raise
                else:
                    continue
            if not handle.accepted:
                raise RuntimeError('the controller rejected the goal')
            result = self._result(handle, timeout, 'the goal result')
            if result.reason_code != Steer.Result.REASON_NOT_READY:
                return result
            time.sleep(0.5)
        return result

    def cancel(self, timeout=5.0):
        """
        Cancel the goal :meth:`run` sent last; return its result once the controller confirmed.

        Waits for the goal's acceptance if it is still on its way. Returns None when no goal
        was accepted; raises TimeoutError when the acceptance, the cancel's answer or the
        result does not come within ``timeout`` s each.
        """
        if self._sent is None:
            return None
        handle = self._followed or self._wait(self._sent, timeout, 'goal acceptance')
        if not handle.accepted:
            return None
        self._wait(self.in_spin_thread(handle.cancel_goal_async), timeout,
                   'answer to the cancel request')
        # an answer without the goal (it had ended already) leaves its result as it was
        return self._result(handle, timeout, 'result of the canceled goal')

    def trigger(self, name, wait=5.0, timeout=30.0):
        """
        Call the std_srvs/Trigger service ``name``; its response, None if it does not exist.

        The service counts as absent when it is not found within ``wait`` s; raises
        TimeoutError when its answer does not come within ``timeout`` s.
        """
        client = self.node.create_client(Trigger, name)
        try:
            if not client.wait_for_service(timeout_sec=wait):
                return None
            return self._wait(self.in_spin_thread(client.call_async, Trigger.Request()), timeout,
                              f'answer of {name}')
        finally:
            self.node.destroy_client(client)

    def register(self, say=print) -> bool:
        """
        Have the tracker take a registration, reset the estimator, wait for its first state.

        Calls ``needle_tracker/register`` (without that service no registration is taken; said),
        then the estimator's ``~/reset`` (its filter starts again from the needle at rest),
        and waits for a valid tip state stamped after the reset (on this node's clock, as the
        graph's; ``use_sim_time`` with a graph on /clock). Returns False when the
        tracker refused (its message said); raises RuntimeError when the reset fails and
        TimeoutError when no valid state comes.
        """
        registered = self.trigger(topics.TRACKER_REGISTER)
        if registered is None:
            say(f'no {topics.TRACKER_REGISTER} service: no registration taken (a controller '
                'that requires one refuses the goal NOT_REGISTERED)')
        elif not registered.success:
            say(f'registration failed: {registered.message}')
            return False
        else:
            say(f'registered: {registered.message}')
        reset = self.trigger(topics.ESTIMATOR_RESET)
        if reset is None or not reset.success:
            raise RuntimeError(f'estimator reset ({topics.ESTIMATOR_RESET}) failed: '
                               f"{'no such service' if reset is None else reset.message}")
        self.wait_ready(60.0, after=self.node.get_clock().now().nanoseconds * 1e-9)
        return True

    def _result(self, handle, timeout, what):
        """
        Return the goal's result; asked again while the server answers STATUS_UNKNOWN.

        The server answers so for a goal it does not know (yet): a result request that
        overtook the goal's acceptance. That answer carries a default result, never an
        outcome.
        """
        end = time.monotonic() + timeout
        while True:
            response = self._wait(self.in_spin_thread(handle.get_result_async),
                                  max(0.0, end - time.monotonic()), what)
            if response.status != GoalStatus.STATUS_UNKNOWN:
                break
            if time.monotonic() > end:
                raise TimeoutError(f'no {what} within {timeout} s: the controller does not know '
                                   'the goal')
            time.sleep(0.1)
        self.status = response.status
        return response.result

    _wait = staticmethod(wait_future)
