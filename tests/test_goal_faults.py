"""Bad data and lost drives through the whole graph: no motion on them, and no false success.

Each test runs the graph of one Table I trial against the sim plant, injects a
fault as a careless or unlucky rig would (samples published beside the
tracker's, a node killed, stalled or restarted) and reads the outcome back
from the goal's result and the trial's bag.
"""
import os
import signal
import time

import numpy as np
import pytest
from needle_steering_msgs.action import Steer
from needle_steering_msgs.msg import TrackerSample
from std_srvs.srv import Trigger

from needle_common import topics
from needle_common.conversions import point, sec_to_stamp, stamp_to_sec, vector3, xyz
from needle_experiments.node_processes import NodeProcess, wait_for
from needle_experiments.trial_analysis import TOPICS, read_bag

pytestmark = pytest.mark.slow
R = Steer.Result
SUCCEEDED = (R.REASON_PASSED_TARGET, R.REASON_WITHIN_TOLERANCE, R.REASON_TRAJECTORY_END)
HOLD_TIMEOUT = 5.0            # config/needle_controller.yaml
MM = 1e3


def true_error(bag, target):
    return float(np.linalg.norm(xyz(bag[topics.GROUND_TRUTH][-1].pose.position) - np.asarray(target)))


def no_false_success(result, bag, target):
    """The acceptance rule: a goal that ended SUCCEEDED is within 1 mm of its target."""
    err = true_error(bag, target)
    print(f'result {result.reason_code} ({result.reason}); true final error {err * MM:.3f} mm')
    assert result.reason_code not in SUCCEEDED or err <= 1e-3, (result.reason, err)
    return err


def far_valid_states(bag, distance=0.01):
    """Valid tip states further than ``distance`` [m] from the truth at about the same time."""
    truth = bag[topics.GROUND_TRUTH]
    t = np.array([stamp_to_sec(m.header.stamp) for m in truth])
    out = []
    for m in bag[topics.TIP_STATE]:
        if m.valid:
            i = min(np.searchsorted(t, stamp_to_sec(m.header.stamp)), len(t) - 1)
            if np.linalg.norm(xyz(m.pose.position) - xyz(truth[i].pose.position)) > distance:
                out.append(m)
    return out


def publish_samples(trial, positions, stamps):
    """Publish TrackerSamples beside the sim tracker's, once the estimator has matched us."""
    node = trial.client.node
    pub = node.create_publisher(TrackerSample, topics.TRACKER_SAMPLE, 10)
    wait_for(lambda: pub.get_subscription_count() >= 2, 10, what='estimator and recorder matched')
    for p, stamp in zip(positions, stamps):
        msg = TrackerSample(position=point(p), tangent=vector3([0.0, 0.0, 1.0]), visible=True)
        msg.header.stamp, msg.header.frame_id = sec_to_stamp(stamp), topics.BASE_FRAME
        pub.publish(msg)
        time.sleep(0.001)


def test_a_future_stamped_sample_is_dropped_and_moves_nothing(table1_trial, tmp_path):
    trial = table1_trial()
    trial.wait_depth(0.02)
    t_inject = time.time()
    publish_samples(trial, [[4546.0, 0.0, 0.0]], [t_inject + 1e6])
    result = trial.result()
    trial.close()
    bag = read_bag(tmp_path / 'bag', TOPICS + (topics.DIAGNOSTICS,))
    assert far_valid_states(bag) == []
    states = [m for m in bag[topics.TIP_STATE] if stamp_to_sec(m.header.stamp) > t_inject]
    valid_stamps = [t_inject] + [stamp_to_sec(m.header.stamp) for m in states if m.valid]
    longest = max(np.diff(valid_stamps))
    print(f'longest time without a valid tip state after the future sample: {longest:.3f} s')
    assert longest <= 0.5
    future = [int(kv.value) for d in bag[topics.DIAGNOSTICS] for s in d.status for kv in s.values
              if s.name.startswith('needle_estimator') and kv.key == 'future']
    assert future and future[-1] == 1
    assert result.reason_code == R.REASON_PASSED_TARGET
    assert no_false_success(result, bag, trial.goal.target) < 0.3e-3


def test_a_burst_of_offset_samples_reinitialises_nothing_and_the_goal_ends_on_target(
        table1_trial, tmp_path):
    trial = table1_trial()
    trial.wait_depth(0.02)
    now = time.time()
    publish_samples(trial, [[10.0, 0.0, 0.05]] * 30, now + np.arange(30) * 0.001)
    result = trial.result()
    trial.close()
    bag = read_bag(tmp_path / 'bag', TOPICS + (topics.DIAGNOSTICS,))
    counts = [{kv.key: kv.value for kv in s.values} for d in bag[topics.DIAGNOSTICS] for s in d.status
              if s.name.startswith('needle_estimator')][-1]
    print(f"estimator: {counts['rejected']} rejected, {counts['dropped']} dropped (older than its "
          f"state), {counts['reinitialisations']} re-initialisations")
    assert int(counts['rejected']) + int(counts['dropped']) >= 30   # none fused
    assert int(counts['reinitialisations']) == 0
    assert far_valid_states(bag) == []
    no_false_success(result, bag, trial.goal.target)
    assert result.reason_code == R.REASON_PASSED_TARGET
    assert true_error(bag, trial.goal.target) < 0.3e-3


def truth_depth_after(bag, t):
    return [m.insertion_depth for m in bag[topics.GROUND_TRUTH] if stamp_to_sec(m.header.stamp) > t]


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
                         params=trial.params / 'robot_driver.yaml', log_path=trial.logs / 'driver2.log')
    trial.graph.procs['robot_driver'] = driver
    log = trial.logs / 'driver2.log'
    wait_for(lambda: 'configured:' in log.read_text(), 30, what='the restarted driver configured')
    # the drives faulted on the lost master heartbeat: reset them, then autostart activates
    assert call(trial.client.node, '/robot_driver/recover').success
    wait_for(lambda: 'active: drives OPERATION_ENABLED' in log.read_text(), 30,
             what='the restarted driver active')
    t_active = time.time()
    time.sleep(2.0)
    trial.close()
    depth = truth_depth_after(read_bag(tmp_path / 'bag'), t_active)
    print(f'after the restart: the carriage moved {(max(depth) - min(depth)) * MM:.4f} mm')
    assert len(depth) > 50 and max(depth) - min(depth) < 1e-6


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


def call(node, service):
    client = node.create_client(Trigger, service)
    assert client.wait_for_service(timeout_sec=10)
    future = client.call_async(Trigger.Request())
    wait_for(future.done, 30, what=f'{service} response')
    return future.result()


def test_drives_faulted_by_a_driver_stall_end_the_goal_and_recover_moves_nothing(
        table1_trial, tmp_path):
    """The driver stopped 0.8 s: the drives' consumer heartbeat faults them; the goal ends at
    once on the driver's report, and ~/recover then re-enables drives that stay still."""
    trial = table1_trial()
    trial.wait_depth(0.02)
    pid = trial.graph.procs['robot_driver'].proc.pid
    os.kill(pid, signal.SIGSTOP)
    time.sleep(0.8)
    os.kill(pid, signal.SIGCONT)
    t_cont = time.time()
    result = trial.result(HOLD_TIMEOUT + 5.0)
    print(f'goal ended {trial.ended - t_cont:.2f} s after the driver resumed: {result.reason}')
    assert result.reason_code == R.REASON_DRIVER_LOST
    reply = call(trial.client.node, '/robot_driver/recover')
    assert reply.success, reply.message
    t_recovered = time.time()
    time.sleep(2.0)
    trial.close()
    depth = truth_depth_after(read_bag(tmp_path / 'bag'), t_recovered)
    print(f'after ~/recover: the carriage moved {(max(depth) - min(depth)) * MM:.4f} mm')
    assert len(depth) > 50 and max(depth) - min(depth) < 1e-6


def test_an_estimator_restart_mid_goal_keeps_the_depth_measured(table1_trial, tmp_path):
    trial = table1_trial()
    trial.wait_depth(0.03)
    est = trial.graph.procs['needle_estimator']
    assert est.stop() == 0
    trial.graph.procs['needle_estimator'] = NodeProcess(
        'needle_estimator', 'estimator_node', trial.domain_id,
        params=trial.params / 'needle_estimator.yaml', log_path=trial.logs / 'estimator2.log')
    result = trial.result()
    trial.close()
    bag = read_bag(tmp_path / 'bag')
    truth = bag[topics.GROUND_TRUTH]
    travelled = truth[-1].insertion_depth - truth[0].insertion_depth
    print(f'goal depth {result.insertion_depth * MM:.2f} mm, true {travelled * MM:.2f} mm')
    assert abs(result.insertion_depth - travelled) < 1e-3
    no_false_success(result, bag, trial.goal.target)


def test_a_stall_of_the_whole_host_makes_no_depth_jump(table1_trial, tmp_path):
    """Every process of the graph stopped 3 s at once, as a host stall stops them: no tip state
    may then claim motion the drives did not make."""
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
