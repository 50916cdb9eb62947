"""The report of a point trial: metrics, CSV, Markdown and figures against a known insertion."""
import csv
from types import SimpleNamespace

from geometry_msgs.msg import PointStamped
from needle_common import topics
from needle_common.conversions import point, pose, sec_to_stamp, xyz
from needle_experiments import report
from needle_experiments.trial_analysis import (estimate_errors, invalid_while_steering,
                                               point_errors, point_metrics, target_motion)
from needle_model.so3 import rot_z
from needle_steering_msgs.msg import ControllerStatus, NeedleCommand, TipState
import numpy as np
from PIL import Image
import pytest

T0, SPEED, DURATION = 1000.0, 5e-3, 10.0       # start [s], insertion speed [m/s], its time [s]
TARGET = np.array([0.0, 0.0, SPEED * DURATION + 1e-4])     # 0.1 mm beyond the stop
SENSED_OFFSET = 2e-5                            # the estimate 0.02 mm short of the truth


def stamped(msg, t):
    msg.header.stamp = sec_to_stamp(t)
    return msg


def straight_insertion():
    """Return a bag as read_bag does: 10 s along z at 5 mm/s, then 2 s at rest; 100 Hz."""
    bag = {t: [] for t in (topics.GROUND_TRUTH, topics.TIP_STATE, topics.NEEDLE_COMMAND,
                           topics.CONTROLLER_STATUS, topics.CONTROLLER_TARGET,
                           topics.TARGET_TRUTH, topics.TRACKER_SAMPLE)}
    for k in range(1201):
        t = T0 + k / 100
        depth = SPEED * min(t - T0, DURATION)
        moving = t - T0 < DURATION
        p = np.array([0.0, 0.0, depth])
        bag[topics.GROUND_TRUTH].append(stamped(TipState(pose=pose(np.eye(3), p),
                                                         insertion_depth=depth, valid=True), t))
        sensed = p - [0.0, 0.0, SENSED_OFFSET]
        bag[topics.TIP_STATE].append(stamped(TipState(pose=pose(np.eye(3), sensed),
                                                      insertion_depth=depth, valid=True), t))
        bag[topics.NEEDLE_COMMAND].append(stamped(NeedleCommand(u1=SPEED if moving else 0.0), t))
        state = ControllerStatus.STATE_STEERING if moving else ControllerStatus.STATE_DONE
        bag[topics.CONTROLLER_STATUS].append(stamped(ControllerStatus(
            state=state, error_norm=float(np.linalg.norm(TARGET - sensed))), t))
        bag[topics.CONTROLLER_TARGET].append(stamped(PointStamped(point=point(TARGET)), t))
    return bag


@pytest.fixture(scope='module')
def bag():
    return straight_insertion()


def test_the_metrics_are_the_final_errors_and_the_insertion_time(bag):
    m = point_metrics(bag, TARGET)
    assert m.true_error == pytest.approx(1e-4, abs=1e-9)
    assert m.sensed_error == pytest.approx(1e-4 + SENSED_OFFSET, abs=1e-9)
    assert m.insertion_time == pytest.approx(DURATION - 0.01, abs=1e-6)
    assert m.insertion_depth == pytest.approx(SPEED * DURATION)
    assert m.invalid_tip_states == 0.0


def test_invalid_tip_states_are_counted_while_the_controller_steers_only(bag):
    held = {**bag, topics.TIP_STATE: [TipState(header=s.header, pose=s.pose, valid=k % 4 != 0
                                               or k > 1000)
                                      for k, s in enumerate(bag[topics.TIP_STATE])]}
    # steering from k = 0 to 999 (10 s at 100 Hz): every fourth state there is invalid
    assert invalid_while_steering(held) == pytest.approx(0.25, abs=1e-9)


def test_estimate_errors_are_the_roll_and_the_curvature_of_valid_states_while_inserting(bag):
    """States rolled 3 deg (5 deg once the needle stopped), k 2 % high; every fifth invalid."""
    true_k = 7.8
    truth = [TipState(header=m.header, pose=m.pose, insertion_depth=m.insertion_depth,
                      curvature=true_k, valid=True) for m in bag[topics.GROUND_TRUTH]]
    states = [TipState(header=m.header, insertion_depth=m.insertion_depth,
                       pose=pose(rot_z(np.radians(3.0 if k < 1000 else 5.0)),
                                 xyz(m.pose.position)),
                       curvature=true_k * 1.02, valid=k % 5 != 0)
              for k, m in enumerate(bag[topics.TIP_STATE])]
    roll, curvature = estimate_errors({**bag, topics.GROUND_TRUTH: truth,
                                       topics.TIP_STATE: states}, from_depth=0.04)
    # inserting from k = 0 to 999; 800 of those valid, 200 of them from 40 mm (k >= 800) on
    assert len(roll) == 800 and np.allclose(roll, np.radians(3.0))
    assert len(curvature) == 160 and np.allclose(curvature, 0.02)


def test_the_error_series_end_at_the_last_insertion_command(bag):
    t, true, ts, sensed, stop = point_errors(bag, TARGET)
    assert stop == pytest.approx(DURATION - 0.01, abs=1e-6)
    assert t[0] == 0.0 and t[-1] == pytest.approx(stop) and ts[-1] == pytest.approx(stop)
    assert true[0] == pytest.approx(TARGET[2]) and true[-1] == pytest.approx(1e-4 + SPEED / 100)
    assert np.all(sensed > true)                # the estimate is short of the truth


def test_target_motion_is_timed_and_measured_from_the_start_of_the_insertion(bag):
    moving = {**bag, topics.TARGET_TRUTH: []}
    drift = 1e-3                                # m/s along x, from 1 s before the insertion
    for k in range(1401):
        t = T0 - 2.0 + k / 100
        q = TARGET + [drift * max(t - (T0 - 1.0), 0.0), 0.0, 0.0]
        moving[topics.TARGET_TRUTH].append(stamped(PointStamped(point=point(q)), t))
    t, d, stop = target_motion(moving)
    assert stop == pytest.approx(DURATION - 0.01, abs=1e-6)
    assert t[0] == pytest.approx(0.0, abs=1e-9) and t[-1] == pytest.approx(stop)
    assert d[0] == pytest.approx(0.0, abs=1e-9)     # not the 1 mm it moved before the insertion
    assert d[-1] == pytest.approx(drift * stop, abs=1e-9)
    with pytest.raises(ValueError, match='target ground truth'):
        target_motion(bag)


def test_the_report_writes_the_csv_the_table_and_each_figure_as_png_and_pdf(bag, tmp_path):
    record = {'trial': 3, 'seed': 7, 'goal': {'target': TARGET.tolist(), 'paper_error': 0.0014},
              'result': {'reason_code': 0, 'reason': 'e_z <= 0: error stopped decreasing'},
              'metrics': point_metrics(bag, TARGET).as_dict()}
    exp = SimpleNamespace(name='table1', title='Table I', seed=7)
    text = report.write(tmp_path, exp, [record], bags={3: bag})
    rows = list(csv.DictReader((tmp_path / 'trials.csv').open()))
    assert len(rows) == 1 and rows[0]['trial'] == '3'
    assert float(rows[0]['true_error_m']) == pytest.approx(1e-4, abs=1e-9)
    assert float(rows[0]['insertion_time_s']) == pytest.approx(DURATION - 0.01, abs=1e-6)
    assert '| 3 | [0 0 50.1] | 1.40 | 0.10 | 0.12 | 10.0 |' in text
    md = (tmp_path / 'report.md').read_text()
    for stem in ('fig5_tip_paths', 'fig7_error_vs_time'):
        assert f'![{stem}]({stem}.png)' in md
        with Image.open(tmp_path / f'{stem}.png') as png:
            assert round(png.info['dpi'][0]) == report.DPI
        assert (tmp_path / f'{stem}.pdf').read_bytes().startswith(b'%PDF')
    assert not (tmp_path / 'fig6_trajectory.png').exists()     # no trajectory goal
