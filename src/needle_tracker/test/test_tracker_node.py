"""
The tracker node in its own process on an emulated Aurora, through DDS.

Raw samples in aurora with the frame clock's stamps, ~/register refused without
joint states and then taken, the Registration (transient local) against the
field generator's truth, samples and the target in needle_base, the device
pulled and plugged back, and the link process crashing.
"""
import os
import signal
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped
from needle_bringup.processes import NodeProcess, wait_for
from needle_bringup.profiles import config_dir
from needle_common import topics
from needle_common.conversions import sec_to_stamp, stamp_to_sec, xyz
from needle_common.qos import LATCHED, sensor_log, STREAM
from needle_model.so3 import matrix_from_quat
from needle_steering_msgs.msg import Registration, TrackerSample
from needle_tracker.registration import bevel_offset
import numpy as np
import pytest
from sensor_msgs.msg import JointState
from sim_plant.aurora_emulator import AuroraFault
from std_srvs.srv import Trigger
import yaml

TIP, TARGET = 0x0A, 0x0B
TARGET_POSITION = np.array([0.01, -0.015, 0.09])        # m, needle_base
COILS = {TIP: (np.zeros(3), np.array([0.0, 0.0, 1.0])),  # the tip at rest in needle_base
         TARGET: (TARGET_POSITION, np.array([0.0, 0.0, 1.0]))}
INSERTION, ROTATION = 0.002, 0.7


class Joints:
    """Publishes 50 Hz joint states of the needle at rest while ``on`` is set."""

    def __init__(self, node):
        self.pub = node.create_publisher(JointState, topics.JOINT_STATES, STREAM)
        self.on, self.stop = threading.Event(), threading.Event()
        threading.Thread(target=self.run, daemon=True).start()

    def run(self):
        while not self.stop.wait(0.02):
            if self.on.is_set():
                msg = JointState(name=[topics.INSERTION_JOINT, topics.ROTATION_JOINT],
                                 position=[INSERTION, ROTATION])
                msg.header.stamp = sec_to_stamp(time.time())
                self.pub.publish(msg)


def register(node):
    client = node.create_client(Trigger, '/needle_tracker/register')
    assert client.wait_for_service(timeout_sec=10)
    future = client.call_async(Trigger.Request())
    wait_for(future.done, 10.0, what='the ~/register answer')
    return future.result()


def test_tracker_node(fed_aurora, test_node, domain_id, tmp_path):
    aurora = fed_aurora(COILS)
    r_base, p_base = aurora.field.needle_base()         # the truth in aurora
    phi0 = bevel_offset(r_base[:, 2], -r_base[:, 1], ROTATION)
    params = tmp_path / 'tracker.yaml'
    params.write_text(yaml.safe_dump({'needle_tracker': {'ros__parameters': {
        'device': str(aurora.pty.link_path), 'target_handle': TARGET, 'bevel_offset': phi0,
        'registration': {'samples': 20}}}}))
    node = test_node.node
    got = {name: [] for name in ('raw', 'raw_target', 'tip', 'target', 'registration', 'diag')}
    samples = sensor_log(100)                           # the tracker's are best effort
    for name, kind, topic, qos in (('raw', TrackerSample, topics.TRACKER_RAW_SAMPLE, samples),
                                   ('raw_target', PointStamped, topics.TRACKER_RAW_TARGET,
                                    samples),
                                   ('tip', TrackerSample, topics.TRACKER_SAMPLE, samples),
                                   ('target', PointStamped, topics.TRACKER_TARGET, samples),
                                   ('diag', DiagnosticArray, topics.DIAGNOSTICS, STREAM)):
        node.create_subscription(kind, topic, got[name].append, qos)
    arrivals = []                                       # of raw samples, time.monotonic()
    node.create_subscription(TrackerSample, topics.TRACKER_RAW_SAMPLE,
                             lambda _: arrivals.append(time.monotonic()), samples)
    joints = Joints(node)
    log = tmp_path / 'tracker.log'
    tracker = NodeProcess('needle_tracker', 'tracker_node', domain_id,
                          params=[config_dir() / 'needle_tracker.yaml', params], log_path=log)
    try:
        wait_for(lambda: len(got['raw']) > 120, 30.0, what='raw samples')
        raw = got['raw'][-80:]                          # 2 s, after the frame clock's first
        assert all(m.header.frame_id == topics.TRACKER_FRAME and m.visible for m in raw)
        positions = np.array([xyz(m.position) for m in raw])
        assert np.abs(positions - p_base).max() < 0.6e-3        # 0.1 mm noise per axis
        assert np.allclose([xyz(m.tangent) for m in raw], r_base[:, 2], atol=1e-3)
        err = aurora.errors([m.frame_number for m in raw],
                            [stamp_to_sec(m.header.stamp) for m in raw])
        p99 = np.percentile(np.abs(err), 99)
        stalled = np.mean(np.diff(arrivals[-80:]) > 0.06)  # two frames late: the host is busy
        stamps = (f'node stamps: error p99 {p99 * 1e3:.3f} ms, median '
                  f'{np.median(err) * 1e3:+.3f} ms; {stalled:.1%} of the samples over 60 ms late')
        print(stamps)
        assert got['raw_target'] and not got['tip'] and not got['target']   # not registered

        answer = register(node)                         # no joint state yet
        assert not answer.success and 'no joint state' in answer.message, answer.message
        joints.on.set()
        time.sleep(0.2)
        answer = register(node)
        assert answer.success, answer.message + log.read_text()
        print(answer.message)
        assert 'registered from 20 samples' in answer.message

        node.create_subscription(Registration, topics.TRACKER_REGISTRATION,
                                 got['registration'].append, LATCHED)       # a late joiner
        wait_for(lambda: got['registration'], 5.0, what='the latched Registration')
        reg = got['registration'][0]
        assert (reg.header.frame_id, reg.child_frame_id) == (topics.TRACKER_FRAME,
                                                             topics.BASE_FRAME)
        assert reg.samples == 20 and 0 < reg.position_spread < 0.5e-3
        assert (reg.insertion_joint, reg.rotation_joint, reg.bevel_offset) == \
            (INSERTION, ROTATION, phi0)
        q = reg.transform.rotation
        assert np.allclose(matrix_from_quat([q.x, q.y, q.z, q.w]), r_base, atol=3e-3)
        assert np.linalg.norm(xyz(reg.transform.translation) - p_base) < 0.15e-3

        wait_for(lambda: len(got['tip']) > 40 and got['target'], 5.0,
                 what='needle_base samples')
        tip = got['tip'][-40:]
        assert all(m.header.frame_id == topics.BASE_FRAME and m.visible for m in tip)
        assert np.abs([xyz(m.position) for m in tip]).max() < 0.6e-3
        assert np.allclose([xyz(m.tangent) for m in tip], [0.0, 0.0, 1.0], atol=3e-3)
        assert {m.frame_number for m in tip} <= {m.frame_number for m in got['raw']}
        assert np.linalg.norm(xyz(got['target'][-1].point) - TARGET_POSITION) < 0.6e-3

        aurora.pty.inject(AuroraFault('link_closed', 1.5))   # the cable pulled for 1.5 s
        time.sleep(0.5)
        lost = len(got['raw'])
        time.sleep(0.5)
        assert len(got['raw']) == lost                  # nothing while the device is gone
        wait_for(lambda: len(got['raw']) > lost + 40, 10.0, what='samples after reconnecting')
        assert all(m.visible for m in got['raw'][-20:])

        def diagnosed(key, value):
            values = {kv.key: kv.value for kv in got['diag'][-1].status[0].values}
            return values[key] == value and values['connected'] == 'True'
        wait_for(lambda: got['diag'] and diagnosed('reconnections', '1'), 3.0,
                 what='the reconnection in diagnostics')

        values = {kv.key: kv.value for kv in got['diag'][-1].status[0].values}
        os.kill(int(values['link_pid']), signal.SIGSEGV)   # as ndicapy on a corrupted reply
        crashed = len(got['raw'])
        wait_for(lambda: len(got['raw']) > crashed + 40, 10.0, what='samples after the crash')
        wait_for(lambda: diagnosed('link_process_restarts', '1'), 3.0,
                 what='the restart in diagnostics')
        values = {kv.key: kv.value for kv in got['diag'][-1].status[0].values}
        assert int(values['device_errors']) >= 1 and values['registered'] == 'True'
        assert values['link_pid'] != str(os.getpid()) and values['reconnections'] == '2'
        assert got['tip'][-1].header.frame_id == topics.BASE_FRAME    # still registered
        # the link hop is a part of the delay from a reply to its sample, both measured
        assert 0.0 < float(values['link_delay_p50']) < float(values['publish_delay_p50'])
        assert float(values['link_delay_p99']) <= float(values['publish_delay_p99'])
        print({k: values[k] for k in ('frames', 'repeated_frames', 'device_errors',
                                      'crc_errors', 'timeouts', 'reconnections',
                                      'link_process_restarts')})
    finally:
        joints.stop.set()
        code = tracker.stop()
    assert code == 0, log.read_text()
    if stalled > 0.02:
        pytest.skip(f'the host stalled the node: stamps not judged ({stamps})')
    assert p99 <= 1e-3, stamps
