"""
send_goal: send one Steer goal to a running graph and follow it to its end.

    send_goal X Y Z [--moving] [--tolerance M] [--max-depth M] [--register]   # a target [m]
    send_goal --file FILE [--goal N] [--tolerance M] [--max-depth M] [--register]

What ``ros2 action send_goal /controller/steer`` would do, with the result
spelled out; --namespace NS: to the graph in NS (``bringup --namespace``).
X Y Z: the target in needle_base, the initial tip frame [m];
--moving: MODE_MOVING_POINT (the target then follows controller/target).
FILE: an experiment (a name of config/experiments/ or a YAML file of that
form: its goal N, default 1); a YAML file holding one goal as an experiment
lists them (``target: [x, y, z]`` or ``trajectory: {form: eq24, A, B, w,
duration, step}``); or a CSV trajectory, header ``t,x,y,z`` and optionally
``vx,vy,vz`` (s, m, m/s in needle_base). --tolerance and --max-depth [m]: 0,
the default, leaves them to the controller's parameters. --register: first
have the tracker take a registration (``needle_tracker/register``) and reset the
estimator, as the experiment runner does before each trial (the needle at
rest where the goal starts). A goal refused
NOT_READY is sent again twice (the graph may be coming up). Prints the
feedback (error norm, sigma, insertion depth) at --rate Hz and the result;
Ctrl-C (or SIGTERM) cancels the goal and waits until the controller confirms.

Exit status: 0 the goal succeeded; 1 it ended otherwise (refused, missed,
aborted, canceled); 2 bad arguments or file; 3 no action server within --wait
seconds; 4 interrupted and the cancel not confirmed (check the needle:
``echo /controller/status``).
"""
import argparse
import math
import os
from pathlib import Path
import signal
import sys
import time

from action_msgs.msg import GoalStatus
from needle_common import topics
from needle_common.param_spec import ConfigError
from needle_steering_msgs.action import Steer
import yaml

from .experiment_config import Goal, goal_from, load
from .paths import trajectory_from_csv
from .run_experiment import experiment_path
from .trial_client import goal_message, TrialClient

OK, NOT_SUCCEEDED, BAD_ARGUMENTS, NO_SERVER, CANCEL_UNCONFIRMED = range(5)
ATTEMPTS = 3                   # sends of a goal refused NOT_READY
CANCEL_TIMEOUT = 5.0           # [s] for each step of a cancel
REASONS = {getattr(Steer.Result, n): n[len('REASON_'):]
           for n in dir(Steer.Result) if n.startswith('REASON_')}
MM = 1e3


def goal_of_file(path, number=1) -> Goal:
    """Return the goal a file gives (module text); ConfigError or ValueError say why not."""
    if Path(path).suffix == '.csv':
        return Goal(trajectory=trajectory_from_csv(path))
    path = experiment_path(path)
    try:
        raw = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f'{path}: {exc}') from None
    if isinstance(raw, dict) and 'goals' in raw:
        goals = load(path).goals
        if not 1 <= number <= len(goals):
            raise ConfigError(f'{path}: no goal {number}: --goal must be 1..{len(goals)}')
        return goals[number - 1]
    return goal_from(raw, path.name)


def goal_of(args) -> Steer.Goal:
    """Return the Steer goal the parsed arguments ask for."""
    if args.file is not None:
        msg = goal_message(goal_of_file(args.file, args.goal))
    else:
        msg = goal_message(Goal(target=tuple(args.target)))
        if args.moving:
            msg.mode = Steer.Goal.MODE_MOVING_POINT
    msg.tolerance, msg.max_insertion_depth = args.tolerance, args.max_depth
    return msg


def _length(text):
    value = float(text)
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f'{text}: must be a finite length >= 0 [m]')
    return value


def _coordinate(text):
    value = float(text)
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f'{text}: must be finite [m]')
    return value


def parse_args(argv):
    """Return the tool's options; exit 2 (argparse) on bad ones."""
    ap = argparse.ArgumentParser(
        prog='send_goal', description=__doc__.split('\n\n')[0],
        epilog='exit status: 0 succeeded, 1 not succeeded, 2 bad arguments, 3 no action server, '
               '4 cancel not confirmed')
    ap.add_argument('target', nargs='*', type=_coordinate, metavar='X Y Z',
                    help='target point in needle_base [m]')
    ap.add_argument('--file', help='an experiment, a goal YAML or a trajectory CSV, not X Y Z')
    ap.add_argument('--goal', type=int, default=1, help='which goal of an experiment (from 1)')
    ap.add_argument('--moving', action='store_true',
                    help='moving target: it follows /controller/target (X Y Z only)')
    ap.add_argument('--tolerance', type=_length, default=0.0,
                    help="stop tolerance on ||e|| [m] (0: the controller's)")
    ap.add_argument('--max-depth', type=_length, default=0.0,
                    help="insertion depth limit of the goal [m] (0: the controller's)")
    ap.add_argument('--register', action='store_true',
                    help='first register the tracker (needle_tracker/register), reset the '
                         'estimator')
    ap.add_argument('--rate', type=float, default=2.0, help='progress lines per second (0: none)')
    ap.add_argument('--wait', type=float, default=10.0,
                    help='seconds to wait for the action server')
    ap.add_argument('--timeout', type=float, default=300.0,
                    help='seconds to wait for the result before canceling the goal')
    ap.add_argument('--domain', type=int, default=int(os.environ.get('ROS_DOMAIN_ID', '0') or 0),
                    help="the graph's ROS domain (default $ROS_DOMAIN_ID, else 0)")
    ap.add_argument('--namespace', default='/', help="the graph's namespace (default the root)")
    args = ap.parse_args(argv)
    if (args.file is None) == (len(args.target) == 0):
        ap.error('give a target X Y Z or --file FILE')
    if args.file is None and len(args.target) != 3:
        ap.error(f'a target is three coordinates X Y Z [m], got {len(args.target)}')
    if args.moving and args.file is not None:
        ap.error('--moving goes with a target X Y Z')
    if not args.rate >= 0:
        ap.error('--rate must be >= 0')
    return args


def progress_line(elapsed, fb) -> str:
    """Format Steer feedback ``fb`` as a progress line (mm and degrees, for humans)."""
    return (f'{elapsed:7.1f} s  depth {fb.insertion_depth * MM:6.1f} mm  '
            f'error {fb.error_norm * MM:7.2f} mm  sigma {math.degrees(fb.sigma):7.1f} deg')


def result_line(status, result) -> str:
    """Format a goal's result for humans: outcome, code, reason, final error, depth, duration."""
    outcome = {GoalStatus.STATUS_SUCCEEDED: 'succeeded', GoalStatus.STATUS_CANCELED: 'canceled',
               GoalStatus.STATUS_ABORTED: 'aborted'}.get(status, f'status {status}')
    code = REASONS.get(result.reason_code, str(result.reason_code))
    return (f'{outcome}: {code}: {result.reason}\n'
            f'final error {result.final_error_norm * MM:.3f} mm, insertion depth '
            f'{result.insertion_depth * MM:.1f} mm, {result.duration:.2f} s')


def follow(client, goal, args) -> int:
    """Send ``goal``, print its progress and result; Ctrl-C cancels it. Return the exit status."""
    started, last = time.monotonic(), [-math.inf]

    def progress(fb):
        now = time.monotonic()
        if args.rate > 0 and now - last[0] >= 1.0 / args.rate:
            last[0] = now
            print(progress_line(now - started, fb), flush=True)
    try:
        result = client.run(goal, progress, timeout=args.timeout, attempts=ATTEMPTS)
    except (TimeoutError, KeyboardInterrupt) as exc:
        print(f'send_goal: {exc or "interrupted"}; canceling the goal ...', file=sys.stderr,
              flush=True)
        try:
            result = client.cancel(CANCEL_TIMEOUT)
        except (TimeoutError, KeyboardInterrupt) as again:
            print(f'send_goal: the cancel was not confirmed ({again or "interrupted again"}): '
                  'check the controller (echo /controller/status)', file=sys.stderr, flush=True)
            return CANCEL_UNCONFIRMED
        if result is not None:
            print('send_goal: ' + ('the controller confirmed the cancel'
                                   if client.status == GoalStatus.STATUS_CANCELED
                                   else 'the goal had ended before the cancel'),
                  file=sys.stderr, flush=True)
    if result is None:
        print('send_goal: no goal was accepted', file=sys.stderr, flush=True)
        return NOT_SUCCEEDED
    print(result_line(client.status, result), flush=True)
    return OK if client.status == GoalStatus.STATUS_SUCCEEDED else NOT_SUCCEEDED


def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        goal = goal_of(args)
    except (ConfigError, ValueError, OSError) as exc:
        print(f'send_goal: {exc}', file=sys.stderr)
        return BAD_ARGUMENTS
    signal.signal(signal.SIGTERM, signal.default_int_handler)    # SIGTERM cancels as Ctrl-C does
    client = TrialClient(args.domain, name='send_goal', namespace=args.namespace)
    try:
        if not client.client.wait_for_server(timeout_sec=args.wait):
            print(f'send_goal: no action server {topics.STEER_ACTION} within {args.wait:g} s '
                  f'(ROS_DOMAIN_ID {args.domain}; is the graph up?)', file=sys.stderr)
            return NO_SERVER
        if args.register and not client.register(say=lambda text: print(f'send_goal: {text}')):
            return NOT_SUCCEEDED
        return follow(client, goal, args)
    except KeyboardInterrupt:               # before any goal was sent
        return NOT_SUCCEEDED
    except (RuntimeError, TimeoutError) as exc:     # the registration or the reset failed
        print(f'send_goal: {exc}', file=sys.stderr)
        return NOT_SUCCEEDED
    finally:
        client.close()
