"""send_goal's arguments and files become the Steer goal asked for; its lines for humans."""
import math

from action_msgs.msg import GoalStatus
from needle_common.param_spec import ConfigError
from needle_experiments.paths import trajectory_from_csv
from needle_experiments.send_goal import goal_of, parse_args, progress_line, result_line
from needle_steering_msgs.action import Steer
import pytest

G = Steer.Goal


def goal(*argv):
    return goal_of(parse_args(list(argv)))


def test_a_target_point_with_tolerance_and_depth():
    msg = goal('0.02', '-0.02', '0.085', '--tolerance', '0.0005', '--max-depth', '0.1')
    assert msg.mode == G.MODE_POINT
    assert (msg.target.x, msg.target.y, msg.target.z) == (0.02, -0.02, 0.085)
    assert (msg.tolerance, msg.max_insertion_depth) == (0.0005, 0.1)
    assert goal('0', '0', '0.05', '--moving').mode == G.MODE_MOVING_POINT


@pytest.mark.parametrize('argv', [
    [], ['0.1', '0.2'], ['0', '0', 'nan'], ['0', '0', '0.05', '--tolerance', '-1'],
    ['0', '0', '0.05', '--file', 'table1'], ['--file', 'table1', '--moving'],
    ['0', '0', '0.05', '--rate', '-1'],
])
def test_bad_arguments_exit_2(argv):
    with pytest.raises(SystemExit) as exc:
        parse_args(argv)
    assert exc.value.code == 2


def test_an_experiment_by_name_gives_its_goal_n():
    msg = goal('--file', 'table1', '--goal', '3')
    assert msg.mode == G.MODE_POINT
    assert (msg.target.x, msg.target.y, msg.target.z) == (0.02, -0.02, 0.085)
    with pytest.raises(ConfigError, match='no goal 10: --goal must be 1..9'):
        goal('--file', 'table1', '--goal', '10')


def test_an_experiment_trajectory_is_sampled_as_the_runner_does():
    msg = goal('--file', 'trajectory_phantom')
    assert msg.mode == G.MODE_TRAJECTORY and len(msg.trajectory) == 22 * 20 + 1
    last = msg.trajectory[-1]
    assert last.time_from_start.sec == 22 and last.position.z == pytest.approx(0.003 * 22)


def test_a_goal_yaml_file(tmp_path):
    f = tmp_path / 'helix.yaml'
    f.write_text('trajectory: {form: eq24, A: 0.0003, B: 0.003, w: 0.05, duration: 2, step: 0.5}')
    msg = goal('--file', str(f))
    assert msg.mode == G.MODE_TRAJECTORY and len(msg.trajectory) == 5
    f.write_text('target: [0.0, -0.01, 0.05]\n')
    assert goal('--file', str(f)).target.y == -0.01
    f.write_text('target: [0.0, -0.01]\n')
    with pytest.raises(ConfigError, match='three finite numbers'):
        goal('--file', str(f))


def test_a_csv_trajectory_with_and_without_velocities(tmp_path):
    f = tmp_path / 'line.csv'
    f.write_text('# straight ahead at 2 mm/s\nt,x,y,z\n0,0,0,0\n1,0,0,0.002\n2,0,-0.001,0.004\n')
    msg = goal('--file', str(f), '--max-depth', '0.01')
    assert msg.mode == G.MODE_TRAJECTORY and msg.max_insertion_depth == 0.01
    assert [p.time_from_start.sec for p in msg.trajectory] == [0, 1, 2]
    assert msg.trajectory[0].velocity.z == pytest.approx(0.002)          # finite differences
    assert msg.trajectory[2].position.y == -0.001 and msg.target.z == 0.004
    f.write_text('t,x,y,z,vx,vy,vz\n0,0,0,0,0,0,0.001\n0.5,0,0,0.001,0,0,0.003\n')
    tr = trajectory_from_csv(f)
    assert tr.velocity(0.25)[2] == pytest.approx(0.002) and tr.duration == 0.5


@pytest.mark.parametrize('text, words', [
    ('t,x,y\n0,0,0\n1,0,0\n', 'header'),
    ('t,x,y,z\n0,0,0,0\n', 'at least 2 rows'),
    ('t,x,y,z\n0.1,0,0,0\n1,0,0,0.001\n', 'start at 0'),
    ('t,x,y,z\n0,0,0,0\n0,0,0,0.001\n', 'increase strictly'),
    ('t,x,y,z\n0,0,0,0\n1,0,0,nan\n', 'finite'),
    ('t,x,y,z\n0,0,0,0\n1,0,zero,0\n', 'zero'),
])
def test_bad_csv_files_are_named(tmp_path, text, words):
    f = tmp_path / 'bad.csv'
    f.write_text(text)
    with pytest.raises(ValueError, match=words):
        goal('--file', str(f))


def test_progress_and_result_lines_in_mm():
    fb = Steer.Feedback(error_norm=0.01234, sigma=math.radians(-30.0), insertion_depth=0.0425)
    line = progress_line(3.3, fb)
    assert line == '    3.3 s  depth   42.5 mm  error   12.34 mm  sigma   -30.0 deg'
    r = Steer.Result(reason_code=Steer.Result.REASON_NOT_REGISTERED,
                     reason='refused: not registered', final_error_norm=0.0857,
                     insertion_depth=0.0, duration=0.001)
    assert result_line(GoalStatus.STATUS_ABORTED, r) == (
        'aborted: NOT_REGISTERED: refused: not registered\n'
        'final error 85.700 mm, insertion depth 0.0 mm, 0.00 s')
    r.reason_code = Steer.Result.REASON_PASSED_TARGET
    assert result_line(GoalStatus.STATUS_SUCCEEDED, r).startswith('succeeded: PASSED_TARGET: ')
