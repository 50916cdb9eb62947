"""
Bad data and lost drives through the whole graph: no motion on them, and no false success.

Each test runs the graph of one Table I trial against the sim plant, injects a
fault as a careless or unlucky rig would (samples published beside the
tracker's, a node killed, stalled or restarted) and reads the outcome back
from the goal's result and the trial's bag.
"""
import os
import signal
import time

from needle_common import topics
from needle_common.conversions import point, sec_to_stamp, stamp_to_sec, vector3, xyz
from needle_common.qos import sensor_log
from needle_experiments.node_processes import NodeProcess, wait_for
from needle_experiments.trial_analysis import read_bag, TOPICS
from needle_steering_msgs.action import Steer
from needle_steering_msgs.msg import DriverStatus, TrackerSample
import numpy as np
import pytest
from std_srvs.srv import Trigger

pytestmark = pytest.mark.slow
R = Steer.Result
SUCCEEDED = (R.REASON_PASSED_TARGET, R.REASON_WITHIN_TOLERANCE, R.REASON_TRAJECTORY_END)
HOLD_TIMEOUT = 5.0            # config/needle_controller.yaml
MM = 1e3


def true_error(bag, target):
    return float(np.linalg.norm(xyz(bag[topics.GROUND_TRUTH][-1].pose.position)
                                - np.asarray(target)))


def no_false_success(result, bag, target):
    """Check the acceptance rule: a goal that ended SUCCEEDED is within 1 mm of its target."""
    err = true_error(bag, target)
    print(f'result {result.reason_code} ({result.reason}); true final error {err * MM:.3f} mm')
    assert result.reason_code not in SUCCEEDED or err <= 1e-3, (result.reason, err)
    return err


def far_valid_states(bag, distance=0.01):
    """
    Return the valid tip states further than ``distance`` [m] from the truth.

    At about the same time.
    """
    truth = bag[topics.GROUND_TRUTH]
    t = np.array([stamp_to_sec(m.header.stamp) for m in truth])
    out = []
    for m in bag[topics.TIP_STATE]:
        if m.valid:
            i = min(np.searchsorted(t, stamp_to_sec(m.header.stamp)), len(t) - 1)
            if np.linalg.norm(xyz(m.pose.position) - xyz(truth[i].pose.position)) > distance:
                out.append(m)
    return out


class SamplePublisher:
    """TrackerSamples published beside the sim tracker's, once the estimator and recorder match."""

    def __init__(self, trial):
        node = trial.client.node
        self.pub = node.create_publisher(TrackerSample, topics.TRACKER_SAMPLE, 100)
        wait_for(lambda: self.pub.get_subscription_count() >= 2, 10,
                 what='estimator and recorder matched')

    def publish(self, positions, ahead=0.0, gap=0.0, until=lambda: False):
        """
        Publish one sample per position, ``gap`` s apart, until ``until()`` holds.

        Each is stamped ``ahead`` s past the moment it is sent. Return how many were sent.
        """
        for sent, p in enumerate(positions, 1):
            msg = TrackerSample(position=point(p), tangent=vector3([0.0, 0.0, 1.0]), visible=True)
            msg.header.stamp, msg.header.frame_id = (sec_to_stamp(time.time() + ahead),
                                                     topics.BASE_FRAME)
            self.pub.publish(msg)
            time.sleep(gap)
            if until():
                break
        return sent


def estimator_counts(bag):
    """Return the estimator's last diagnostic values."""
    return [{kv.key: kv.value for kv in s.values} for d in bag[topics.DIAGNOSTICS]
            for s in d.status if s.name.startswith('needle_estimator')][-1]


def test_a_future_stamped_sample_is_dropped_and_moves_nothing(table1_trial, tmp_path):
    trial = table1_trial()
    trial.wait_depth(0.02)
    t_inject = time.time()
    SamplePublisher(trial).publish([[4546.0, 0.0, 0.0]], ahead=1e6)
    result = trial.result()
    trial.close()
    bag = read_bag(tmp_path / 'bag', TOPICS + (topics.DIAGNOSTICS,))
    assert far_valid_states(bag) == []
    valid_after = [stamp_to_sec(m.header.stamp) for m in bag[topics.TIP_STATE]
                   if m.valid and stamp_to_sec(m.header.stamp) > t_inject]
    print(f'first valid tip state {valid_after[0] - t_inject:.3f} s after the future sample')
    assert valid_after[0] - t_inject <= 0.5
    assert int(estimator_counts(bag)['future']) == 1
    assert result.reason_code == R.REASON_PASSED_TARGET
    assert no_false_success(result, bag, trial.goal.target) < 0.3e-3


def test_a_burst_of_offset_samples_reinitialises_nothing_and_the_goal_ends_on_target(
        table1_trial, tmp_path):
    """
    Samples 10 m off, 10 ms apart, until the estimator reacquires: the goal ends on target.

    They are sent while the sim tracker is silent (so that they come in a row): the estimator
    rejects them, reacquires (state invalid) once it has rejected ``max_consecutive_rejections``
    (20) in a row, and resumes with the tracker's next sample; it never re-initialises on them.
    Its sensor-data queue keeps the last 5 samples, so a stall of the estimator longer than 50 ms
    loses some before the filter sees them: the burst goes on (up to 60 samples, within the
    tracker's silence) until the estimator says it reacquires.
    """
    trial = table1_trial(sim_plant={'tracker.silent_from': 4.0, 'tracker.silent_for': 1.2})
    received = []
    trial.client.node.create_subscription(TrackerSample, topics.TRACKER_SAMPLE,
                                          lambda m: received.append(time.time()),
                                          sensor_log(100))
    samples = SamplePublisher(trial)
    estimator_log = trial.logs / 'needle_estimator.log'
    reacquiring = 'samples rejected in a row: tip state invalid'
    trial.wait_depth(0.015)
    wait_for(lambda: received and time.time() - received[-1] > 0.1, 10, what='the tracker silent')
    sent = samples.publish([[10.0, 0.0, 0.05]] * 60, gap=0.01,
                           until=lambda: reacquiring in estimator_log.read_text())
    result = trial.result()
    trial.close()
    bag = read_bag(tmp_path / 'bag', TOPICS + (topics.DIAGNOSTICS,))
    counts = estimator_counts(bag)
    print(f"{sent} sent; estimator: {counts['rejected']} rejected, {counts['dropped']} dropped "
          f"(older than its state), {counts['reinitialisations']} re-initialisations")
    assert int(counts['rejected']) >= 20 and int(counts['reinitialisations']) == 0
    log = estimator_log.read_text()
    assert reacquiring in log and 're-initialised' not in log
    assert far_valid_states(bag) == []
    no_false_success(result, bag, trial.goal.target)
    assert result.reason_code == R.REASON_PASSED_TARGET
    assert true_error(bag, trial.goal.target) < 0.3e-3


def call(node, service, timeout=3.0):
    """
    Return the Trigger service's response, or None without one in ``timeout`` s.

    A killed server's discovery lingers, so a request can find the dead one.
    """
    client = node.create_client(Trigger, service)
    try:
        if not client.wait_for_service(timeout_sec=10):
            return None
        future = client.call_async(Trigger.Request())
        end = time.monotonic() + timeout
        while not future.done() and time.monotonic() < end:
            time.sleep(0.01)
        return future.result() if future.done() else None
    finally:
        node.destroy_client(client)


def recover(trial, timeout=30.0):
    """
    Call the driver's ``~/recover`` until it reports motion enabled; return when it did.

    Again while a set-up of its own still runs.
    """
    node, statuses = trial.client.node, []
    node.create_subscription(DriverStatus, topics.DRIVER_STATUS, statuses.append, 10)
    end = time.monotonic() + timeout
    reply = None
    while time.monotonic() < end:
        reply = call(node, '/robot_driver/recover')
        deadline = time.monotonic() + 3.0
        while reply is not None and reply.success and time.monotonic() < deadline:
            if statuses and statuses[-1].motion_enabled:
                return time.time()
            time.sleep(0.05)
        time.sleep(0.5)
    raise TimeoutError(f'the driver did not recover: {reply and reply.message}; '
                       f'{statuses and statuses[-1].reason}')


def assert_still_after_recovery(trial, tmp_path, what):
    """Recover the driver, wait 2 s, stop the graph: the carriage stood still since."""
    t_recovered = recover(trial)
    time.sleep(2.0)
    trial.close()
    depth = [m.insertion_depth for m in read_bag(tmp_path / 'bag')[topics.GROUND_TRUTH]
             if stamp_to_sec(m.header.stamp) > t_recovered]
    print(f'after {what}: the carriage moved {(max(depth) - min(depth)) * MM:.4f} mm')
    assert len(depth) > 50 and max(depth) - min(depth) < 1e-6


def test_a_killed_driver_ends_the_goal_within_the_hold_timeout_and_its_restart_moves_nothing(
        table1_trial, tmp_path):
    trial = table1_trial()
    trial.wait_depth(0.02)
    t_kill = time.time()
    trial.graph.procs['robot_driver'].kill()
    result = trial.result(HOLD_TIMEOUT + 5.0)
    took = trial.ended - t_kill
    print(f'goal ended {took:.2f} s after the driver was killed: {result.reason}')
    assert result.reason_code == R.REASON_DRIVER_LOST
    assert took <= HOLD_TIMEOUT + 0.5
    driver = NodeProcess('robot_driver', 'driver_node', trial.domain_id,
                         params=trial.params / 'robot_driver.yaml',
                         log_path=trial.logs / 'driver2.log')
    trial.graph.procs['robot_driver'] = driver
    # the drives faulted on the lost master heartbeat: reset them
    assert_still_after_recovery(trial, tmp_path, 'the restart')


def test_a_killed_sim_plant_ends_the_goal_within_the_hold_timeout(table1_trial, tmp_path):
    trial = table1_trial()
    trial.wait_depth(0.02)
    t_kill = time.time()
    trial.graph.procs['sim_plant'].kill()
    result = trial.result(HOLD_TIMEOUT + 5.0)
    took = trial.ended - t_kill
    print(f'goal ended {took:.2f} s after the sim plant was killed: {result.reason}')
    assert result.reason_code == R.REASON_DRIVER_LOST
    assert took <= HOLD_TIMEOUT + 0.5


def test_drives_faulted_by_a_driver_stall_end_the_goal_and_recover_moves_nothing(
        table1_trial, tmp_path):
    """
    The driver stopped 1.6 s, longer than the sim profile's consumer heartbeat timeout (1 s).

    The drives' consumer heartbeat faults them; the goal ends at once on the driver's report, and
    ~/recover then re-enables drives that stay still.
    """
    trial = table1_trial()
    trial.wait_depth(0.02)
    pid = trial.graph.procs['robot_driver'].proc.pid
    os.kill(pid, signal.SIGSTOP)
    time.sleep(1.6)
    os.kill(pid, signal.SIGCONT)
    t_cont = time.time()
    result = trial.result(HOLD_TIMEOUT + 5.0)
    print(f'goal ended {trial.ended - t_cont:.2f} s after the driver resumed: {result.reason}')
    assert result.reason_code == R.REASON_DRIVER_LOST
    assert_still_after_recovery(trial, tmp_path, '~/recover')


def test_an_estimator_restart_mid_goal_keeps_the_depth_measured(table1_trial, tmp_path):
    """
    The goal's depth is the drives' joint, so a restarted estimator leaves it right.

    The goal goes on, or ends ESTIMATE_UNRELIABLE when the new filter's first estimate jumps (it
    starts from one sample), or aborts while the new estimator is not up yet: never a false
    success.
    """
    trial = table1_trial()
    trial.wait_depth(0.03)
    est = trial.graph.procs['needle_estimator']
    assert est.stop() == 0
    trial.graph.procs['needle_estimator'] = NodeProcess(
        'needle_estimator', 'estimator_node', trial.domain_id,
        params=trial.params / 'needle_estimator.yaml', log_path=trial.logs / 'estimator2.log')
    result = trial.result()
    time.sleep(0.5)
    trial.close()
    bag = read_bag(tmp_path / 'bag')
    truth = [m for m in bag[topics.GROUND_TRUTH] if stamp_to_sec(m.header.stamp) <= trial.ended]
    travelled = truth[-1].insertion_depth - truth[0].insertion_depth
    print(f'goal depth {result.insertion_depth * MM:.2f} mm, true {travelled * MM:.2f} mm; '
          f'{result.reason}')
    assert abs(result.insertion_depth - travelled) < 1e-3
    no_false_success(result, bag, trial.goal.target)


def test_a_stall_of_the_whole_host_makes_no_depth_jump(table1_trial, tmp_path):
    """
    Every process of the graph stopped 3 s at once, as a host stall stops them.

    No tip state may then claim motion the drives did not make.
    """
    trial = table1_trial()
    trial.wait_depth(0.03)
    procs = list(trial.graph.procs.values()) + [trial.graph.recorder]
    for p in procs:
        os.kill(p.proc.pid, signal.SIGSTOP)
    time.sleep(3.0)
    for p in procs:
        os.kill(p.proc.pid, signal.SIGCONT)
    result = trial.result()
    trial.close()
    bag = read_bag(tmp_path / 'bag')
    truth = bag[topics.GROUND_TRUTH]
    t = np.array([stamp_to_sec(m.header.stamp) for m in truth])
    worst = 0.0
    for m in bag[topics.TIP_STATE]:
        if m.valid:
            i = min(np.searchsorted(t, stamp_to_sec(m.header.stamp)), len(t) - 1)
            worst = max(worst, abs(m.insertion_depth - truth[i].insertion_depth))
    print(f'worst depth difference of a valid tip state to the truth: {worst * MM:.3f} mm')
    assert worst < 1e-3
    assert far_valid_states(bag, 0.002) == []
    no_false_success(result, bag, trial.goal.target)
