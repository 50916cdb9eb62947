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

from needle_common import topics
from needle_common.conversions import stamp_to_sec
from needle_experiments.run_experiment import main
from needle_experiments.trial_analysis import read_bag
import numpy as np
import pytest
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
    regs = np.array([registration_errors(b) for b in sorted(tmp_path.glob('trial_*/bag'))])
    print(f'registration error, worst of {len(regs)}: position {regs[:, 0].max() * MM:.3f} mm, '
          f'tangent {np.degrees(regs[:, 1].max()):.3f} deg, roll '
          f'{np.degrees(regs[:, 2].max()):.3f} deg')
    assert len(regs) == 3
    assert regs[:, 0].max() <= 0.1e-3 and np.degrees(regs[:, 1].max()) <= 0.2
    assert np.degrees(regs[:, 2].max()) <= 2.0
    assert errs.mean() <= 0.15e-3 and errs.max() <= 0.3e-3
    assert all(r['result']['reason_code'] == 0 for r in records)   # stopped at e_z <= 0 (Sec. V-F)


def test_table2_liver(tmp_path, domain_id):
    """Table II trials 1 (the centre) and 4 (the paper's largest error, 0.8 mm)."""
    records = run('table2', tmp_path, domain_id, '1,4')
    errs = summary(records)
    print(f'Table II trials 1, 4: mean true error {errs.mean() * MM:.3f} mm')
    assert [r['trial'] for r in records] == [1, 4]
    assert errs.mean() <= 0.15e-3


@pytest.mark.parametrize('name', ['trajectory_phantom', 'trajectory_liver'])
def test_trajectory_tracking(name, tmp_path, domain_id):
    rec, = run(name, tmp_path, domain_id)
    rms = rec['metrics']['rms_true_tracking']
    print(f'{name}: RMS true tracking error after 2 s {rms * MM:.3f} mm '
          f"(sensed {rec['metrics']['rms_sensed_tracking'] * MM:.3f} mm)")
    assert rms <= 0.5e-3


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
    trial = table1_trial()
    trial.wait_depth(0.02)
    trial.graph.procs['needle_controller'].kill()
    time.sleep(1.5)
    trial.close()
    bag = read_bag(tmp_path / 'bag')
    last_cmd = max(stamp_to_sec(m.header.stamp) for m in bag[topics.NEEDLE_COMMAND])
    t = np.array([stamp_to_sec(m.header.stamp) for m in bag[topics.GROUND_TRUTH]])
    depth = np.array([m.insertion_depth for m in bag[topics.GROUND_TRUTH]])
    speed = np.diff(depth) / np.diff(t)
    still = t[1:][(t[1:] > last_cmd) & (speed < 0.01 * 5e-3)]
    stop = still[0] - last_cmd
    print(f'carriage stopped {stop * 1e3:.0f} ms after the last command (watchdog 100 ms)')
    assert depth[-1] > 0.02                      # it was inserting when the controller died
    assert stop <= 0.150
    assert np.all(speed[t[1:] > last_cmd + 0.15] < 0.01 * 5e-3)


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
