"""
Acceptance runs of the whole graph against the sim plant, every node its own process.

Each test runs experiments of config/experiments/ through the experiment
runner (the same code as the README's main job), so the figures here are the
ones the reports show. The tracker noise is the default (0.25 mm per axis,
0.3 deg, 40 Hz, with dropouts and outliers). The tables run a few of their
trials (the paper's hardest target and the corners), which keeps the suite
within its time budget; the whole tables are the experiment runs that
docs/figures.md reports (``bash ros2_ws/run_experiment.sh table1``).
"""
from pathlib import Path
import time

import can
from needle_common import topics
from needle_common.conversions import stamp_to_sec
from needle_experiments.run_experiment import main
from needle_experiments.trial_analysis import read_bag
import numpy as np
import pytest
from robot_driver import cob_id
import yaml

REPO = Path(__file__).resolve().parents[1]   # the checkout (tests only)

pytestmark = pytest.mark.slow
MM = 1e3


def run(name, out, domain_id, trials=None):
    args = [name, '--out', str(out), '--domain',
            str(domain_id)] + (['--trials', trials] if trials else [])
    assert main(args) == 0
    return [yaml.safe_load(p.read_text()) for p in sorted(out.glob('trial_*/trial.yaml'))]


def summary(records, key='true_error'):
    errs = np.array([r['metrics'][key] for r in records])
    for r in records:
        m = r['metrics']
        print(f"  trial {r['trial']}: true {m['true_error'] * MM:.3f} mm, sensed "
              f"{m['sensed_error'] * MM:.3f} mm, {m['insertion_time']:.1f} s, "
              f"{r['result']['reason']}")
    return errs


def registration_errors(bag_path):
    """
    Return (position [m], tangent [rad], roll [rad]) errors of the trial's registration.

    Against the sim's field generator: the emulator's needle_base in aurora.
    """
    from needle_model.so3 import matrix_from_quat
    from sim_plant.aurora_frame import FieldGenerator
    reg = read_bag(bag_path, (topics.TRACKER_REGISTRATION,))[topics.TRACKER_REGISTRATION][-1]
    rotation, origin = FieldGenerator().needle_base()
    q = reg.transform.rotation
    r = matrix_from_quat([q.x, q.y, q.z, q.w])
    t = reg.transform.translation
    tangent = np.arccos(np.clip(r[:, 2] @ rotation[:, 2], -1.0, 1.0))
    relative = rotation.T @ r
    roll = np.arctan2(relative[1, 0], relative[0, 0])
    return np.linalg.norm(np.array([t.x, t.y, t.z]) - origin), tangent, abs(roll)


def stamp_ns(header):
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def assert_scene(bag_path, target):
    """
    Check the frames and markers of a trial's bag, read back with rosbags alone.

    ``needle_tip`` in ``needle_base`` on /tf with every tip state that has a pose (same stamp,
    same pose), the true tip on its own frame with the ground truth, ``needle_base`` in
    ``aurora`` on /tf_static as registered, TFMessage hashed as in Jazzy, and markers of the
    path, the target ``target`` [m] and the bound (14) around it. Return (the fraction of the
    recorded tip states with their needle_tip recorded, the fraction of the recorded
    needle_tip with their tip state recorded, the rates [Hz] of the tip states, of needle_tip
    and of the markers): a loaded host makes the recorder lose messages of any topic, so a
    bag shows the rates only where both fractions are 1.
    """
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import get_typestore, Stores
    names = {topics.qualified(t): t for t in (
        topics.TF, topics.TF_STATIC, topics.MARKERS, topics.TIP_STATE, topics.GROUND_TRUTH,
        topics.TRACKER_REGISTRATION, topics.CONTROLLER_STATUS)}
    got = {t: [] for t in names.values()}
    with AnyReader([bag_path]) as reader:   # the definitions the bag carries
        conns = [c for c in reader.connections if c.topic in names]
        jazzy = get_typestore(Stores.ROS2_JAZZY).hash_rihs01('tf2_msgs/msg/TFMessage')
        for c in conns:
            if c.msgtype == 'tf2_msgs/msg/TFMessage':
                assert c.digest == jazzy, f'{c.topic}: {c.digest}'
        for conn, _, raw in reader.messages(connections=conns):
            got[names[conn.topic]].append(reader.deserialize(raw, conn.msgtype))
    frames = {}
    for msg in got[topics.TF]:
        for t in msg.transforms:
            frames.setdefault((t.header.frame_id, t.child_frame_id), []).append(t)
    assert set(frames) == {(topics.BASE_FRAME, topics.TIP_FRAME),
                           (topics.BASE_FRAME, topics.TRUE_TIP_FRAME)}, set(frames)

    def by_stamp(transforms):
        return {stamp_ns(t.header): t.transform.translation for t in transforms}

    def position(p):
        return (p.x, p.y, p.z)

    # a tip state has a pose once the filter is initialised (its covariance is then set)
    states = [m for m in got[topics.TIP_STATE] if np.any(m.covariance)]
    tips = by_stamp(frames[(topics.BASE_FRAME, topics.TIP_FRAME)])
    first, last = min(tips), max(tips)
    inside = [m for m in states if first <= stamp_ns(m.header) <= last]
    matched = [m for m in inside if stamp_ns(m.header) in tips]
    assert len(matched) > 500, f'{len(matched)} of {len(inside)} tip states on /tf'
    for m in matched:
        assert position(tips[stamp_ns(m.header)]) == position(m.pose.position)
    truth = by_stamp(frames[(topics.BASE_FRAME, topics.TRUE_TIP_FRAME)])
    matched_truth = [m for m in got[topics.GROUND_TRUTH] if stamp_ns(m.header) in truth]
    assert len(matched_truth) > 500
    for m in matched_truth:
        assert position(truth[stamp_ns(m.header)]) == position(m.pose.position)

    statics = [t for msg in got[topics.TF_STATIC] for t in msg.transforms]
    reg = got[topics.TRACKER_REGISTRATION][-1]
    assert [(t.header.frame_id, t.child_frame_id) for t in statics][-1:] == \
        [(topics.TRACKER_FRAME, topics.BASE_FRAME)]
    assert position(statics[-1].transform.translation) == position(reg.transform.translation)

    arrays = got[topics.MARKERS]
    seen = {}
    for msg in arrays:
        for m in msg.markers:
            if m.action == 0:                       # visualization_msgs/Marker ADD
                seen[m.ns] = m
    assert {'path', 'target', 'bound', 'torus'} <= set(seen), set(seen)
    path = np.array([position(p) for p in seen['path'].points])
    track = np.array([position(m.pose.position) for m in states if m.valid])
    # the path runs from the entry along the estimates to the estimate of its marker's time
    # (the node keeps one point per 0.5 mm; its queue may lag a little on a loaded host)
    assert np.linalg.norm(path[0]) < 2e-3 and len(path) >= 2
    a, ab = track[:-1], np.diff(track, axis=0)     # the recorded track, gaps bridged straight
    along = np.clip(np.einsum('sk,psk->ps', ab, path[:, None] - a)
                    / np.maximum(np.einsum('sk,sk->s', ab, ab), 1e-18), 0, 1)
    off = np.linalg.norm(a + along[..., None] * ab - path[:, None], axis=2).min(axis=1)
    assert off.max() < 0.5e-3, f'a path point {off.max() * MM:.3f} mm off the estimates'
    drawn = stamp_ns(seen['path'].header)
    then = [m for m in states if m.valid and stamp_ns(m.header) <= drawn][-1]
    assert np.linalg.norm(path[-1] - position(then.pose.position)) < 2e-3
    for ns in ('target', 'bound'):
        p = seen[ns].pose.position
        np.testing.assert_allclose(position(p), target, atol=1e-9)
    beta = got[topics.CONTROLLER_STATUS][-1].beta
    assert seen['bound'].scale.x == pytest.approx(2 * beta) and seen['bound'].color.a < 1

    def rate(stamps):
        return (len(stamps) - 1) / ((max(stamps) - min(stamps)) * 1e-9)

    return (len(matched) / len(inside), len(matched) / len(tips),
            rate([stamp_ns(m.header) for m in inside]), rate(list(tips)),
            rate([stamp_ns(m.markers[0].header) for m in arrays]))


#: Table I trials run here: two opposite corners and the centre, where the paper's error
#: was largest (1.3 mm)
TABLE1_TRIALS = '1,5,9'


def test_table1_phantom(tmp_path, domain_id):
    """Table I through the Aurora emulator, the tracker node and its registration."""
    records = run('table1', tmp_path, domain_id, TABLE1_TRIALS)
    errs = summary(records)
    print(f'Table I trials {TABLE1_TRIALS}: mean true error {errs.mean() * MM:.3f} mm, max '
          f'{errs.max() * MM:.3f} mm')
    assert [r['trial'] for r in records] == [1, 5, 9]
    rates = np.array([assert_scene(tmp_path / f"trial_{r['trial']:02d}" / 'bag',
                                   r['goal']['target']) for r in records])
    for r, (kept, matched, states, tf, markers) in zip(records, rates):
        print(f"  trial {r['trial']}: {kept:.3f} of the tip states with needle_tip, {matched:.3f} "
              f'of needle_tip with the tip state; tip states {states:.1f} Hz, needle_tip '
              f'{tf:.1f} Hz, markers {markers:.2f} Hz')
    # where the recorder lost (almost) nothing of either, needle_tip goes with every tip state
    whole = rates[np.minimum(rates[:, 0], rates[:, 1]) >= 0.97]
    assert len(whole), 'no trial recorded both the tip states and needle_tip whole'
    assert (whole[:, 3] >= 0.97 * whole[:, 2]).all() and whole[:, 3].min() > 90
    # the markers at 5 Hz, never faster; slower only on a host too loaded for a viewer's node
    assert rates[:, 4].max() < 5.5 and rates[:, 4].max() > 4.0
    regs = np.array([registration_errors(b) for b in sorted(tmp_path.glob('trial_*/bag'))])
    print(f'registration error, worst of {len(regs)}: position {regs[:, 0].max() * MM:.3f} mm, '
          f'tangent {np.degrees(regs[:, 1].max()):.3f} deg, roll '
          f'{np.degrees(regs[:, 2].max()):.3f} deg')
    assert len(regs) == 3
    assert regs[:, 0].max() <= 0.1e-3 and np.degrees(regs[:, 1].max()) <= 0.2
    assert np.degrees(regs[:, 2].max()) <= 2.0
    # each trial within the table's 0.3 mm; the mean over 3 trials is not the table's mean
    # (<= 0.15 mm over all 9: docs/figures.md), so it is printed, not judged
    assert errs.max() <= 0.3e-3
    assert all(r['result']['reason_code'] == 0 for r in records)   # stopped at e_z <= 0 (Sec. V-F)


def test_table2_liver(tmp_path, domain_id):
    """Table II trials 1 (the centre) and 4 (the paper's largest error, 0.8 mm)."""
    records = run('table2', tmp_path, domain_id, '1,4')
    errs = summary(records)
    print(f'Table II trials 1, 4: mean true error {errs.mean() * MM:.3f} mm')
    assert [r['trial'] for r in records] == [1, 4]
    assert errs.max() <= 0.3e-3             # the table's mean (<= 0.15 mm): docs/figures.md


@pytest.mark.parametrize('name', ['trajectory_phantom', 'trajectory_liver'])
def test_trajectory_tracking(name, tmp_path, domain_id):
    rec, = run(name, tmp_path, domain_id)
    m = rec['metrics']
    rms = m['rms_true_tracking']
    states = read_bag(tmp_path / 'trial_01' / 'bag')[topics.TIP_STATE]
    stale = sum(not s.valid and s.measurement_age > 0.1 for s in states)   # max_prediction_time
    text = (f'{name}: RMS true tracking error after 2 s {rms * MM:.3f} mm (sensed '
            f"{m['rms_sensed_tracking'] * MM:.3f} mm); tip states invalid while steering "
            f"{m['invalid_tip_states'] * 100:.1f} % ({stale} of the bag's {len(states)} with no "
            'sample fused for 0.1 s)')
    print(text)
    assert rms <= 0.5e-3, text


def test_moving_target(tmp_path, domain_id):
    """Table III trials 1 and 3: the largest error and the largest target motion (11.3 mm)."""
    records = run('table3_deformation', tmp_path, domain_id, '1,3')
    assert [r['trial'] for r in records] == [1, 3]
    errs = summary(records)
    for r in records:
        print(f"  trial {r['trial']}: target moved {r['metrics']['target_displacement'] * MM:.1f} "
              'mm')
        assert r['metrics']['target_displacement'] > 6e-3
    assert errs.max() <= 0.5e-3


def test_controller_killed_mid_insertion_stops_the_carriage(table1_trial, tmp_path):
    """
    The driver's command watchdog zeroes the insertion; the carriage stops within 150 ms.

    Split as the driver's own test splits it, each part on the clock where it happens: from
    the controller's last command (its stamp) to the zero target on the bus (the sim plant's
    CAN trace), and from that frame to the carriage at rest (the ground truth, stamped on the
    clock the simulated drives run on). A stall of this process enters neither.
    """
    trace = tmp_path / 'can.log'
    trial = table1_trial(sim_plant={'can.trace': str(trace)})
    trial.wait_depth(0.02)
    trial.graph.procs['needle_controller'].kill()
    time.sleep(1.5)
    trial.close()                                # the sim plant closes its trace
    bag = read_bag(tmp_path / 'bag')
    last_cmd = max(stamp_to_sec(m.header.stamp) for m in bag[topics.NEEDLE_COMMAND])
    plant = yaml.safe_load((trial.params / 'sim_plant.yaml').read_text())
    rpdo = cob_id.rpdo(1, plant['sim_plant']['ros__parameters']['insertion']['node_id'])
    zero_on_bus = next(m.timestamp for m in can.LogReader(str(trace))
                       if m.arbitration_id == rpdo and m.timestamp > last_cmd
                       and int.from_bytes(bytes(m.data[2:6]), 'little', signed=True) == 0)
    t = np.array([stamp_to_sec(m.header.stamp) for m in bag[topics.GROUND_TRUTH]])
    depth = np.array([m.insertion_depth for m in bag[topics.GROUND_TRUTH]])
    speed = np.diff(depth) / np.diff(t)
    still = t[1:][(t[1:] > zero_on_bus) & (speed < 0.01 * 5e-3)]
    watchdog, ramp = zero_on_bus - last_cmd, still[0] - zero_on_bus
    print(f'carriage stopped {(watchdog + ramp) * 1e3:.0f} ms after the last command: zero '
          f'target on the bus after {watchdog * 1e3:.0f} ms (watchdog 100 ms), at rest '
          f'{ramp * 1e3:.0f} ms after that frame')
    assert depth[-1] > 0.02                      # it was inserting when the controller died
    assert 0.100 <= watchdog                     # zeroed by the watchdog, not before
    assert watchdog + ramp <= 0.150
    assert np.all(speed[t[1:] > still[0]] < 0.01 * 5e-3)


def test_tracker_silence_holds_then_resumes(table1_trial, tmp_path):
    trial = table1_trial(sim_plant={'tracker.silent_from': 5.0, 'tracker.silent_for': 0.5})
    result = trial.result(130.0)
    time.sleep(0.5)
    trial.close()
    bag = read_bag(tmp_path / 'bag')
    samples = np.array([stamp_to_sec(m.header.stamp) for m in bag[topics.TRACKER_SAMPLE]])
    gap = np.argmax(np.diff(samples))
    g0, g1 = samples[gap], samples[gap + 1]
    print(f'tracker silent {g1 - g0:.3f} s; result: {result.reason}, final sensed error '
          f'{result.final_error_norm * MM:.3f} mm')
    assert 0.45 <= g1 - g0 <= 0.6
    moving_cmds = [m for m in bag[topics.NEEDLE_COMMAND] if m.u1 != 0 or m.u2 != 0]
    held = [m for m in moving_cmds if g0 + 0.15 < stamp_to_sec(m.header.stamp) < g1]
    assert held == []                            # no motion on stale data
    assert any(stamp_to_sec(m.header.stamp) > g1 for m in moving_cmds)   # resumed
    assert result.reason_code == 0 and result.final_error_norm < 0.5e-3


def test_curvature_calibration_from_a_recorded_straight_insertion(tmp_path, domain_id):
    """
    Sec. IX-A through the graph.

    Straight insertion recorded, plane + circle fit, parameter written.
    """
    from needle_experiments.calibrate_curvature import main as calibrate
    from needle_tracker.registration import bevel_offset, wrap
    from sim_plant.aurora_frame import FieldGenerator
    params, tracker = tmp_path / 'needle_estimator.yaml', tmp_path / 'needle_tracker.yaml'
    # a wrong curvature and bevel offset to start from: a --write that did nothing fails
    params.write_text((REPO / 'config' / 'needle_estimator.yaml').read_text()
                      .replace('curvature: 7.8125', 'curvature: 5.0'))
    tracker.write_text((REPO / 'config' / 'needle_tracker.yaml').read_text())
    before = yaml.safe_load(params.read_text())['needle_estimator']['ros__parameters']['curvature']
    assert before == 5.0
    assert calibrate(['--run', '--depth', '0.08', '--out', str(tmp_path / 'run'), '--write',
                      str(params),
                      '--write-bevel', str(tracker), '--domain', str(domain_id)]) == 0
    k = yaml.safe_load(params.read_text())['needle_estimator']['ros__parameters']['curvature']
    print(f'calibrated k = {k:.4f} 1/m (true 7.8125, file before {before}): '
          f'{100 * (k / 7.8125 - 1):+.2f} %')
    assert abs(k / 7.8125 - 1) < 0.02
    # the bevel offset against the emulator's field generator (sim profile's default pose)
    rotation, _ = FieldGenerator().needle_base()
    true_phi0 = bevel_offset(rotation[:, 2], -rotation[:, 1], 0.0)
    phi0 = yaml.safe_load(tracker.read_text())['needle_tracker']['ros__parameters']['bevel_offset']
    print(f'calibrated bevel offset {np.degrees(phi0):.2f} deg (true {np.degrees(true_phi0):.2f} '
          'deg)')
    assert abs(np.degrees(wrap(phi0 - true_phi0))) <= 2.0
