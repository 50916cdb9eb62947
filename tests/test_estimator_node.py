"""
The estimator node between processes.

Samples and joint states in, tip states out; target coil samples in, the filtered target out.
"""
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped
from needle_common import topics
from needle_common.conversions import frame, point, sec_to_stamp, stamp_to_sec, vector3, xyz
from needle_experiments.node_processes import NodeProcess, wait_for
from needle_model.so3 import log_so3
from needle_model.unicycle import propagate
from needle_steering_msgs.msg import TipState, TrackerSample
import numpy as np
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

K = 1 / 0.128
U1, U2 = 0.005, 0.5
TARGET = np.array([0.01, -0.015, 0.09])


class FakeRig:
    """
    Publishes a noisy 40 Hz tracker, its target coil, and 100 Hz joint states.

    The target coil is at TARGET; the joint states are of a needle following model (1).
    """

    def __init__(self, node):
        self.node = node
        self.samples = node.create_publisher(TrackerSample, topics.TRACKER_SAMPLE, 10)
        self.joints = node.create_publisher(JointState, topics.JOINT_STATES, 10)
        self.targets = node.create_publisher(PointStamped, topics.TRACKER_TARGET, 10)
        self.target_stamps = set()
        self.rng = np.random.default_rng(0)
        self.silent = threading.Event()
        self.joints_on = threading.Event()
        self.stop = threading.Event()
        self.t0 = time.time()
        self.truth = []
        self.thread = threading.Thread(target=self.run, daemon=True)

    def pose(self, t):
        # still before t0
        return propagate(np.eye(3), np.zeros(3), U1, U2, K, max(t - self.t0, 0.0))

    def run(self):
        n = 0
        while not self.stop.is_set():
            now = time.time()
            moved = max(now - self.t0, 0.0)
            js = JointState(name=[topics.INSERTION_JOINT, topics.ROTATION_JOINT],
                            position=[U1 * moved, U2 * moved], velocity=[U1, U2])
            js.header.stamp = sec_to_stamp(now)
            if self.joints_on.is_set():
                self.joints.publish(js)
            if n % 4 == 0 and not self.silent.is_set():   # 40 Hz of 100 Hz
                r, p = self.pose(now)
                msg = TrackerSample(position=point(p + self.rng.normal(scale=2.5e-4, size=3)),
                                    tangent=vector3(r[:, 2]), visible=True, frame_number=n // 4)
                msg.header.stamp = sec_to_stamp(now)
                self.samples.publish(msg)
                target = PointStamped(point=point(TARGET + self.rng.normal(scale=2.5e-4, size=3)))
                target.header.stamp, target.header.frame_id = msg.header.stamp, topics.BASE_FRAME
                self.target_stamps.add(stamp_to_sec(target.header.stamp))
                self.targets.publish(target)
            n += 1
            time.sleep(0.01)


def test_estimator_tracks_and_marks_silence(test_node, domain_id, tmp_path):
    states, diags, targets = [], [], []
    test_node.node.create_subscription(TipState, topics.TIP_STATE, states.append, 100)
    test_node.node.create_subscription(PointStamped, topics.CONTROLLER_TARGET, targets.append, 100)
    test_node.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, diags.append, 10)
    est = NodeProcess('needle_estimator', 'estimator_node', domain_id,
                      log_path=tmp_path / 'est.log')
    rig = FakeRig(test_node.node)
    try:
        wait_for(lambda: all(p.get_subscription_count() > 0
                             for p in (rig.samples, rig.joints, rig.targets)),
                 20, what='estimator subscriptions')
        rig.t0 = float('inf')                            # the needle stands still
        rig.thread.start()
        wait_for(lambda: len(states) > 50, 5.0, what='tip states')
        assert not any(s.valid for s in states)          # no joint state yet: nothing to steer on
        rig.t0 = time.time()
        rig.joints_on.set()
        time.sleep(4.0)
        recent = [s for s in states[-50:] if s.valid]   # the last 0.5 s
        assert len(recent) > 40, (tmp_path / 'est.log').read_text()
        errs = [np.linalg.norm(frame(s.pose)[1]
                               - rig.pose(s.header.stamp.sec + s.header.stamp.nanosec * 1e-9)[1])
                for s in recent]
        rms = np.sqrt(np.mean(np.square(errs)))
        print(f'estimate RMS error over the last 0.5 s: {rms * 1e3:.3f} mm (samples: 0.433 mm 3-D '
              'RMS)')
        assert rms < 0.2e-3
        # the whole frame, roll included: the filter started with the needle at rest in its
        # initial frame, so its roll is known and the joint motion carries it on
        angles = [np.linalg.norm(log_so3(frame(s.pose)[0].T
                                         @ rig.pose(stamp_to_sec(s.header.stamp))[0]))
                  for s in recent]
        print(f'orientation error over the last 0.5 s: worst {np.degrees(max(angles)):.2f} deg')
        assert max(angles) < np.radians(3.0)
        last = recent[-1]
        assert abs(last.insertion_depth - U1 * 4.0) < 2e-3 and abs(last.theta - U2 * 4.0) < 0.3
        assert np.trace(np.reshape(last.covariance, (6, 6))) > 0

        assert len(targets) > 0.9 * len(rig.target_stamps) > 50     # each coil sample filtered
        assert all(t.header.frame_id == topics.BASE_FRAME
                   and stamp_to_sec(t.header.stamp) in rig.target_stamps
                   for t in targets)
        target_rms = np.sqrt(np.mean([np.sum((xyz(t.point) - TARGET) ** 2)
                                      for t in targets[-40:]]))
        print(f'filtered target RMS error over the last 1 s: {target_rms * 1e3:.3f} mm '
              f'(coil samples: 0.433 mm 3-D RMS)')
        assert target_rms < 0.2e-3

        rig.silent.set()                       # tracker silent: predictions go on, marked invalid
        t_silent = time.time()
        wait_for(lambda: states and not states[-1].valid, 2.0,
                 what='an invalid state after silence')
        age = states[-1].measurement_age
        print(f'state invalid {time.time() - t_silent:.3f} s after the tracker fell silent (age '
              f'{age:.3f} s)')
        assert 0.1 <= age < 0.2
        rig.silent.clear()
        wait_for(lambda: states[-1].valid, 2.0, what='valid states once samples resume')

        # joint states 0.3 s late (a stalled driver process) while the drives move on: the
        # joints go on with the drives up to max_joint_age (0.1 s), never held where the
        # feedback stopped; past it they are not known and no state is valid
        rig.joints_on.clear()
        t_late, n_late = time.time(), len(states)
        time.sleep(0.3)
        rig.joints_on.set()
        wait_for(lambda: states[-1].valid, 2.0, what='valid states once joint states resume')
        late = [(stamp_to_sec(s.header.stamp) - t_late, s) for s in states[n_late:]
                if t_late < stamp_to_sec(s.header.stamp) < t_late + 0.3]
        known = [s for age, s in late if age < 0.08]
        worst = max(abs(s.insertion_depth - U1 * (stamp_to_sec(s.header.stamp) - rig.t0))
                    for s in known)
        valid_past = [age for age, s in late if s.valid and age > 0.13]
        print(f'joint states 0.3 s late: {len(known)} states within 0.08 s, worst depth error '
              f'{worst * 1e3:.4f} mm; valid states past 0.13 s: {len(valid_past)}')
        assert len(known) > 4 and all(s.valid for s in known) and worst < 0.05e-3
        assert not valid_past

        wait_for(lambda: any(s.values for d in diags for s in d.status), 3.0, what='diagnostics')
        values = {kv.key: kv.value for kv in diags[-1].status[0].values}
        assert int(values['fused']) > 50 and int(values['rejected']) == 0

        client = test_node.node.create_client(Trigger, '/needle_estimator/reset')
        assert client.wait_for_service(timeout_sec=10)
        future = client.call_async(Trigger.Request())
        wait_for(future.done, 5.0, what='reset response')
        assert future.result().success
        # the reset forgets the state and its counters; fresh samples initialise it again
        fused_before = int(values['fused'])
        t_reset, n_diag = time.time(), len(diags)
        wait_for(lambda: len(diags) > n_diag, 3.0, what='diagnostics after the reset')
        values = {kv.key: kv.value for kv in diags[-1].status[0].values}
        assert int(values['fused']) < fused_before, (values['fused'], fused_before)
        n_states = len(states)
        wait_for(lambda: any(s.valid and stamp_to_sec(s.header.stamp) > t_reset + 0.1
                             for s in states[n_states:]),
                 2.0, what='a valid state after the reset')
        after = [s for s in states[n_states:] if s.valid][-10:]
        errs = [np.linalg.norm(frame(s.pose)[1] - rig.pose(stamp_to_sec(s.header.stamp))[1])
                for s in after]
        print('after the reset: worst position error of the last valid states '
              f'{max(errs) * 1e3:.3f} mm')
        assert max(errs) < 1e-3
    finally:
        rig.stop.set()
        assert est.stop() == 0
