"""
Two sim graphs in two namespaces on one ROS domain, side by side, each with its own plant.

Each graph (its own CAN server port and emulated Aurora) steers to its own target, one goal
after the other, while the other graph runs idle: the commands of one never reach the other's
topics, and the idle needle never moves. One goal at a time and no recorders: two graphs
steering at once take all of a 2-core host, and their goals then end on the host's stalls.
Even one at a time the two graphs load such a host to its limit, and a goal may end with the
estimate held just before its end: the controller then reports it unreliable rather than a
success, which is allowed here (the subject is crosstalk) while the needle is at its target.
The latency path stays at normal priority (``realtime_ready=False``): the first graph's at
SCHED_FIFO left the second too little CPU to start (its tracker got 9 of 40 samples per second
and the graph was not ready in 60 s).
"""
import time

from needle_common import topics
from needle_common.conversions import stamp_to_sec, xyz
from needle_steering_msgs.action import Steer
from needle_steering_msgs.msg import NeedleCommand, TipState
import numpy as np
import pytest

pytestmark = pytest.mark.slow
#: [m] in needle_base: short insertions, mirrored, so that the commands differ
TARGETS = {'/rig_a': (0.005, -0.005, 0.06), '/rig_b': (-0.005, 0.005, 0.06)}
ENDED_AT_TARGET = (Steer.Result.REASON_PASSED_TARGET, Steer.Result.REASON_WITHIN_TOLERANCE,
                   Steer.Result.REASON_ESTIMATE_UNRELIABLE)


def test_two_namespaced_graphs_on_one_domain_steer_apart(table1_trial, test_node):
    seen = {ns: [] for ns in TARGETS}
    truth = {}
    for ns in TARGETS:
        test_node.node.create_subscription(NeedleCommand,
                                           topics.qualified(topics.NEEDLE_COMMAND, ns),
                                           seen[ns].append, 1000)
        test_node.node.create_subscription(TipState, topics.qualified(topics.GROUND_TRUTH, ns),
                                           lambda m, ns=ns: truth.__setitem__(ns, m), 10)
    trials = {ns: table1_trial(ns.strip('/'), target=target, namespace=ns, go=False,
                               record=False, realtime_ready=False)
              for ns, target in TARGETS.items()}
    results, idle = {}, {}
    for ns, trial in trials.items():                # both graphs up: one goal at a time
        other = next(o for o in TARGETS if o != ns)
        before = xyz(truth[other].pose.position)
        trial.go()
        results[ns] = trial.result(130.0)
        time.sleep(0.5)                             # the needle stopped, its truth in
        idle[other] = np.linalg.norm(xyz(truth[other].pose.position) - before)
    commanders = {ns: {(i.node_namespace, i.node_name) for i in
                       test_node.node.get_publishers_info_by_topic(
                           topics.qualified(topics.NEEDLE_COMMAND, ns))}
                  for ns in TARGETS}
    errors = {ns: np.linalg.norm(xyz(truth[ns].pose.position) - TARGETS[ns]) for ns in TARGETS}
    for ns, result in results.items():
        print(f'{ns}: {result.reason}, true error {errors[ns] * 1e3:.3f} mm; moved '
              f'{idle[ns] * 1e3:.6f} mm while the other steered; {len(seen[ns])} commands seen, '
              f'{len([m for m in seen[ns] if m.u1 > 0])} inserting; commanders '
              f'{sorted(commanders[ns])}')
    for ns, result in results.items():
        assert result.reason_code in ENDED_AT_TARGET
        assert errors[ns] < 1e-3                    # at its own target, 14 mm from the other
        assert idle[ns] < 1e-6                      # the other graph's commands moved nothing
        assert commanders[ns] == {(ns, 'needle_controller')}
        # keep-last-1 commands: an observer the host starves sees some of them, not all
        assert any(m.u1 > 0 for m in seen[ns])
    a, b = ({(stamp_to_sec(m.header.stamp), m.u1, m.u2) for m in seen[ns]} for ns in TARGETS)
    assert not a & b                            # no command on both graphs' topics
