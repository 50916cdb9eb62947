"""
Every fault of the emulated Aurora through the whole graph, during one Table I goal.

One graph (Table I trial 3 at half the insertion speed, so that the goal
outlasts the campaign) steers while each fault is injected in turn on the sim
plant's Aurora (``/sim_plant/inject_tracker_fault``), each once the graph
steers again after the one before. The trial's bag is read back; per fault:
the tracker's diagnostic names the cause, no tip sample of the faulty spell
passes as visible, the controller commands zero and the carriage stands while
the data is bad, and visible samples come again within 2 s of the fault's end.
The goal still ends on its target, and no visible sample is further from the
truth than the sim tracker's noise allows.
"""
import time

from needle_common import topics
from needle_common.conversions import stamp_to_sec, xyz
from needle_common.qos import sensor_log
from needle_experiments.node_processes import wait_for
from needle_experiments.trial_analysis import read_bag, TOPICS
from needle_steering_msgs.msg import TipState, TrackerSample
from needle_steering_msgs.srv import InjectAuroraFault
import numpy as np
import pytest

pytestmark = pytest.mark.slow
DURATION = 1.5              # s of each fault: a diagnostic (1 Hz) falls inside
SETTLE = 0.3                # s from a fault's start to zero commands (0.1 s state age + 0.1 s)
MM = 1e3


def _counter(name):
    return lambda message, values, before: int(values[name]) > int(before.get(name, 0))


def _names(text):
    return lambda message, values, before: text in message or text in ' '.join(values.values())


#: kind: (request fields, the diagnostic that names it, whether the data is void meanwhile)
FAULTS = {
    'coil_missing': ({}, _names('tip coil missing'), True),
    'out_of_volume': ({}, _names('tip coil out of volume'), True),
    'partly_out_of_volume': ({}, _names('tip coil partly out of volume'), True),
    'crc_errors': ({'crc_fraction': 1.0}, _counter('crc_errors'), True),
    'silent': ({}, _names('no reply for'), True),
    'link_closed': ({}, _counter('device_errors'), True),
    'repeated_frames': ({}, _names('no new frame'), True),
    'field_generator': ({}, _names('field generator disconnected'), True),
    'slow_replies': ({'delay': 0.3}, _names('slow replies'), False),
}


class Campaign:
    """The injections (kind -> (sent, acknowledged) wall times) and the trial's bag."""

    def __init__(self, trial, bag_path):
        self.trial, self.bag_path = trial, bag_path
        self.injected = {}
        node = trial.client.node
        self.visible = []                           # receive times of visible tip samples
        node.create_subscription(TrackerSample, topics.TRACKER_SAMPLE,
                                 lambda m: m.visible and self.visible.append(time.time()),
                                 sensor_log(100))
        self.depth = []
        node.create_subscription(TipState, topics.GROUND_TRUTH,
                                 lambda m: self.depth.append(m.insertion_depth), 100)
        self.client = node.create_client(InjectAuroraFault, '/sim_plant/inject_tracker_fault')
        assert self.client.wait_for_service(timeout_sec=10)

    def inject(self, kind, fields):
        request = InjectAuroraFault.Request(kind=kind, duration=DURATION, **fields)
        sent = time.time()
        future = self.client.call_async(request)
        wait_for(future.done, 5.0, what=f'the {kind} injection')
        assert future.result().success, future.result().message
        self.injected[kind] = (sent, time.time())

    def steering_again(self, kind):
        """Until visible samples come and the carriage moves 0.3 mm after the fault's end."""
        end = self.injected[kind][0] + DURATION
        wait_for(lambda: time.time() > end and self.visible and self.visible[-1] > end,
                 10.0, what=f'visible samples after {kind}')
        depth = self.depth[-1]
        wait_for(lambda: self.depth[-1] > depth + 0.3e-3, 10.0, what=f'insertion after {kind}')

    def run(self):
        self.trial.wait_depth(0.005)
        for kind, (fields, _, _) in FAULTS.items():
            assert self.trial.ended is None, f'the goal ended before {kind}'
            self.inject(kind, fields)
            self.steering_again(kind)
        self.result = self.trial.result()
        self.trial.close()
        self.bag = read_bag(self.bag_path, TOPICS + (topics.DIAGNOSTICS, topics.TRACKER_SAMPLE))
        self.diagnostics = [(stamp_to_sec(d.header.stamp), s.message,
                             {kv.key: kv.value for kv in s.values})
                            for d in self.bag[topics.DIAGNOSTICS] for s in d.status
                            if s.name.startswith('needle_tracker')]


@pytest.fixture(scope='module')
def campaign(tmp_path_factory, module_trial):
    tmp = tmp_path_factory.mktemp('tracker_faults')
    # no outliers or dropouts of the sim's own: a far sample or a missing coil is the faults'
    # (the 1 Hz diagnostic names the latest frame's state: a dropout there hides a fault)
    c = Campaign(module_trial(tmp, needle_controller={'lambda1': 0.0025},
                              sim_plant={'tracker.outlier_probability': 0.0,
                                         'tracker.dropout_probability': 0.0}), tmp / 'bag')
    c.run()
    return c


def within(msgs, start, end):
    return [m for m in msgs if start < stamp_to_sec(m.header.stamp) < end]


def test_the_goal_ends_on_target_and_no_visible_sample_is_far_from_the_truth(campaign):
    bag = campaign.bag
    truth = bag[topics.GROUND_TRUTH]
    t = np.array([stamp_to_sec(m.header.stamp) for m in truth])
    p = np.array([xyz(m.pose.position) for m in truth])
    samples = [m for m in bag[topics.TRACKER_SAMPLE] if m.visible]
    i = np.clip(np.searchsorted(t, [stamp_to_sec(m.header.stamp) for m in samples]), 0,
                len(t) - 1)
    off = np.linalg.norm(np.array([xyz(m.position) for m in samples]) - p[i], axis=1)
    final = np.linalg.norm(p[-1] - np.asarray(campaign.trial.goal.target))
    print(f'{len(samples)} visible samples, at most {off.max() * MM:.3f} mm from the truth; '
          f'result {campaign.result.reason}; true final error {final * MM:.3f} mm')
    assert off.max() < 1.5e-3            # 6 sigma of the sim tracker's noise per axis
    assert campaign.result.reason_code == campaign.result.REASON_PASSED_TARGET
    assert final < 0.5e-3


@pytest.mark.parametrize('kind', FAULTS)
def test_fault(campaign, kind):
    """
    Diagnosed by its cause; on void data nothing visible, zero commands and no motion.

    Visible samples again within 2 s of its end.
    """
    _, diagnosed, void = FAULTS[kind]
    sent, acked = campaign.injected[kind]
    end = sent + DURATION
    bag = campaign.bag
    before = ([values for stamp, _, values in campaign.diagnostics if stamp < sent] or [{}])[-1]
    seen = [(message, values) for stamp, message, values in campaign.diagnostics
            if sent < stamp < end + 1.5]
    assert any(diagnosed(m, v, before) for m, v in seen), [m for m, _ in seen]

    visible_after = [stamp_to_sec(m.header.stamp) for m in bag[topics.TRACKER_SAMPLE]
                     if m.visible and stamp_to_sec(m.header.stamp) > end]
    back = visible_after[0] - end
    held = within(bag[topics.NEEDLE_COMMAND], acked + SETTLE, end)
    depth = [m.insertion_depth for m in within(bag[topics.GROUND_TRUTH], acked + SETTLE, end)]
    moved = max(depth) - min(depth)
    print(f'{kind}: "{seen[0][0]}"; carriage moved {moved * MM:.4f} mm in the spell; '
          f'visible samples {back:.3f} s after its end')
    assert back <= 2.0
    if void:
        assert not [m for m in within(bag[topics.TRACKER_SAMPLE], acked + 0.05, end - 0.05)
                    if m.visible]
        assert held and all(m.u1 == 0.0 and m.u2 == 0.0 for m in held)
        assert moved < 0.02e-3
