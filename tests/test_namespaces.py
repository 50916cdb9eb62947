"""
Two sim graphs in two namespaces on one ROS domain, side by side, each with its own plant.

The graph in ``/rig_a`` is whole and steers to its target; the one in ``/rig_b`` is the
motion path of a second rig (its sim plant with its own CAN server and Aurora, and its
driver, drives enabled): the topics where a command or a sample could cross over. The
commands of ``/rig_a`` never reach ``/rig_b``'s topics, ``/rig_b``'s needle never moves, and
``/rig_a``'s estimator never takes ``/rig_b``'s joint states or samples (its goal ends on
target). ``/rig_b`` is not whole because two whole graphs overload a 2-core host: each takes
about 130 % of a core, and their goals then end on tip states held by the host's stalls.
"""
import time

from needle_common import topics
from needle_common.conversions import xyz
from needle_experiments.experiment_config import Goal, load
from needle_experiments.graph import Graph, write_params
from needle_experiments.run_experiment import experiment_path, trial_overrides
from needle_steering_msgs.action import Steer
from needle_steering_msgs.msg import NeedleCommand, TipState
import numpy as np
import pytest
from sim_plant.can_server import free_port

pytestmark = pytest.mark.slow
#: [m] in needle_base: a short insertion
TARGET = (0.005, -0.005, 0.06)
SUCCEEDED = (Steer.Result.REASON_PASSED_TARGET, Steer.Result.REASON_WITHIN_TOLERANCE)
MOTION_PATH = ('sim_plant', 'robot_driver')


def test_two_namespaced_graphs_on_one_domain_stay_apart(table1_trial, test_node, domain_id,
                                                        tmp_path):
    seen = {ns: [] for ns in ('/rig_a', '/rig_b')}
    truth = {}
    for ns in seen:
        test_node.node.create_subscription(NeedleCommand,
                                           topics.qualified(topics.NEEDLE_COMMAND, ns),
                                           seen[ns].append, 1000)
        test_node.node.create_subscription(TipState, topics.qualified(topics.GROUND_TRUTH, ns),
                                           lambda m, ns=ns: truth.__setitem__(ns, m), 10)
    values = trial_overrides(load(experiment_path('table1')), Goal(target=TARGET), 11,
                             free_port())
    rig_b = Graph(write_params(tmp_path / 'rig_b' / 'params', values, namespace='/rig_b'),
                  domain_id, tmp_path / 'rig_b' / 'logs', nodes=MOTION_PATH, namespace='/rig_b')
    try:
        trial = table1_trial('rig_a', target=TARGET, namespace='/rig_a', go=False,
                             record=False)
        time.sleep(0.5)
        before = xyz(truth['/rig_b'].pose.position)
        trial.go()
        result = trial.result(130.0)
        time.sleep(0.5)                             # the needle stopped, its truth in
        moved_b = np.linalg.norm(xyz(truth['/rig_b'].pose.position) - before)
        commanders = {ns: {(i.node_namespace, i.node_name) for i in
                           test_node.node.get_publishers_info_by_topic(
                               topics.qualified(topics.NEEDLE_COMMAND, ns))}
                      for ns in seen}
        joint_publishers = {(i.node_namespace, i.node_name) for i in
                            test_node.node.get_publishers_info_by_topic(
                                topics.qualified(topics.JOINT_STATES, '/rig_b'))}
    finally:
        codes = rig_b.stop()
    error = np.linalg.norm(xyz(truth['/rig_a'].pose.position) - np.asarray(TARGET))
    print(f'/rig_a: {result.reason}, true error {error * 1e3:.3f} mm; {len(seen["/rig_a"])} '
          f'commands seen; /rig_b moved {moved_b * 1e3:.6f} mm, {len(seen["/rig_b"])} commands '
          f'on its topic; commanders {commanders}; rig_b exit codes {codes}')
    assert result.reason_code in SUCCEEDED and error < 1e-3
    assert moved_b < 1e-6                           # /rig_a's commands moved nothing there
    assert commanders == {'/rig_a': {('/rig_a', 'needle_controller')}, '/rig_b': set()}
    assert seen['/rig_b'] == [] and any(m.u1 > 0 for m in seen['/rig_a'])
    assert joint_publishers == {('/rig_b', 'robot_driver')}
