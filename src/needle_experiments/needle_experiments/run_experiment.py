"""
run_experiment: run an experiment of config/experiments/ against the sim plant, or on a rig.

    run_experiment NAME|FILE [--out DIR] [--trials 1,3-5] [--domain N] [--running-graph]

Per trial: writes the parameter files, starts the graph (four node processes)
and the recorder, waits for a valid tip state, sends the Steer goal, prints
progress, stops the graph, computes the trial's figures from its bag, and
writes results: DIR/trial_NN/{bag, params, logs, trial.yaml}, then the
per-trial CSV, the Markdown report with the paper's table beside ours, and the
plots (report.py). ``experiment_report DIR`` rebuilds the report from the bags.

``--running-graph``: the graph already up (``bringup sim|rig``) runs every
trial, with its own parameters (the experiment's overrides are not applied).
Before each trial the operator is told to reposition the needle and press
Enter (stdin); the runner then has the tracker take a registration
(``/needle_tracker/register``, where that service exists), resets the estimator
(``/needle_estimator/reset``), waits for a valid tip state after the reset
(``TrialClient.register``), records the trial's bag and sends the goal;
Ctrl-C cancels a running goal.
The figures need the sim plant's ground truth: without it (a rig) each trial
reports what the controller sensed, and no report is written.
"""
import argparse
import os
from pathlib import Path
import signal
import sys
import time

from needle_bringup import profiles
from needle_common import topics
from needle_common.param_spec import ConfigError
from sim_plant.can_server import free_port, url
import yaml

from . import report
from .experiment_config import load
from .graph import Graph, RECORDER, write_params
from .node_processes import NodeProcess
from .trial_analysis import point_metrics, read_bag, trajectory_metrics
from .trial_client import goal_message, TrialClient

COAST = 0.5   # s recorded after the goal ends, so the bag holds the needle at rest
CANCEL_TIMEOUT = 5.0   # s for each step of canceling a goal on Ctrl-C


def experiment_path(name) -> Path:
    """
    Return a YAML file as given, or an installed experiment by name.

    The installed one is config/experiments/NAME.yaml.
    """
    path = Path(name)
    return path if path.suffix in ('.yaml', '.yml') else profiles.experiment_file(name)


def trial_overrides(exp, goal, seed, port) -> dict:
    """Per-node parameter overrides of one trial."""
    plant = dict(exp.plant, **{'tracker.seed': seed, 'can.port': port})
    if goal.moving:
        plant.update({'target.enabled': True, 'target.position': list(goal.target),
                      'target.displacement': list(goal.moving.displacement),
                      'target.start': goal.moving.start, 'target.duration': goal.moving.duration})
    driver = dict(exp.driver, **{'bus.channel': url(port)})
    return {'sim_plant': plant, 'robot_driver': driver, 'needle_estimator': exp.estimator,
            'needle_controller': exp.controller}


def goal_record(goal) -> dict:
    if goal.trajectory is not None:
        return {'trajectory': dict(vars(goal.trajectory), form='eq24')}
    rec = {'target': list(goal.target), 'paper_error': goal.paper_error}
    if goal.moving:
        rec['moving'] = {'displacement': list(goal.moving.displacement),
                         'start': goal.moving.start,
                         'duration': goal.moving.duration}
    return rec


def metrics_of(bag_path, goal):
    """Return the trial's figures from its bag; None without the sim plant's ground truth."""
    bag = read_bag(bag_path)
    if not bag[topics.GROUND_TRUTH]:
        return None
    if goal.trajectory is not None:
        return trajectory_metrics(bag, goal.trajectory)
    return point_metrics(bag, goal.target)


def progress_printer(number, total, started):
    """Return a feedback callback that prints the trial's progress once a second."""
    last = [0.0]

    def progress(fb):
        now = time.monotonic()
        if now - last[0] >= 1.0:
            last[0] = now
            print(f'  trial {number} of {total}  {now - started:6.1f} s  '
                  f'depth {fb.insertion_depth * 1e3:5.1f} mm  error {fb.error_norm * 1e3:6.2f} mm',
                  flush=True)
    return progress


def write_record(folder: Path, number, seed, goal, result, codes) -> dict:
    """Return the trial's record (goal, result, exit codes, figures); write folder/trial.yaml."""
    record = {'trial': number, 'seed': seed, 'goal': goal_record(goal),
              'result': {'reason_code': result.reason_code, 'reason': result.reason,
                         'final_error_norm': result.final_error_norm,
                         'insertion_depth': result.insertion_depth, 'duration': result.duration},
              'exit_codes': codes}
    metrics = metrics_of(folder / 'bag', goal)
    record['metrics'] = metrics.as_dict() if metrics is not None else None
    (folder / 'trial.yaml').write_text(yaml.safe_dump(record, sort_keys=False))
    return record


def run_trial(exp, number, goal, seed, folder: Path, domain_id, total, started) -> dict:
    port = free_port()
    params = write_params(folder / 'params', trial_overrides(exp, goal, seed, port))
    graph = Graph(params, domain_id, folder / 'logs', bag=folder / 'bag')
    client = TrialClient(domain_id)
    try:
        client.wait_ready(60.0, alive=lambda: not graph.dead(), recorded=TrialClient.RECORDED)
        result = client.run(goal_message(goal), progress_printer(number, total, started))
        time.sleep(COAST)
    finally:
        client.close()
        codes = graph.stop()
    return write_record(folder, number, seed, goal, result, codes)


def operator_prompt(number, total, goal) -> str:
    """Say what the operator must do before a trial on the running graph."""
    if goal.trajectory is not None:
        what = f'trajectory (24) for {goal.trajectory.duration:g} s'
    else:
        what = 'target [' + ' '.join(f'{v * 1e3:g}' for v in goal.target) + '] mm in needle_base'
    return (f'Trial {number} of {total}: {what}.\n'
            '  Reposition the needle for this trial (back it out with `retract`, move the tissue '
            'or the entry point as the protocol says)\n'
            '  and leave it at rest; then press Enter: the tracker is registered, the estimator '
            'reset and the goal sent (Ctrl-C ends the run).')


def ask(text, stdin):
    """Print ``text``, wait for a line on ``stdin``; EOFError when stdin is closed."""
    print(text, flush=True)
    if not stdin.readline():
        raise EOFError('no operator input: stdin closed')


def prepare_trial(client, number, total, goal, stdin):
    """Wait for the operator's go, then register and reset (again if the tracker refused)."""
    ask(operator_prompt(number, total, goal), stdin)
    while not client.register(say=lambda text: print(f'  {text}', flush=True)):
        ask('  Check the tracker and the needle, then press Enter to register again '
            '(Ctrl-C ends the run).', stdin)


def run_trial_on_graph(number, goal, folder: Path, client, domain_id, total, started,
                       stdin) -> dict:
    """Run one trial on the graph already up: the operator's go, register, reset, goal, bag."""
    prepare_trial(client, number, total, goal, stdin)
    (folder / 'logs').mkdir(parents=True, exist_ok=True)
    recorder = NodeProcess(*RECORDER, domain_id, args=['-o', str(folder / 'bag')],
                           log_path=folder / 'logs' / 'record.log')
    try:
        client.wait_ready(60.0, recorded=client.published(TrialClient.RECORDED))
        try:
            result = client.run(goal_message(goal), progress_printer(number, total, started))
        except KeyboardInterrupt:
            print('run_experiment: interrupted; canceling the goal ...', flush=True)
            client.cancel(CANCEL_TIMEOUT)
            raise
        time.sleep(COAST)
    finally:
        code = recorder.stop()
    return write_record(folder, number, None, goal, result, {'record': code})


def trial_line(rec) -> str:
    """Format the trial's result: its figures, or what the controller sensed without them."""
    m, r = rec['metrics'], rec['result']
    if m is None:
        return (f"trial {rec['trial']}: sensed final error {r['final_error_norm'] * 1e3:.3f} mm, "
                f"depth {r['insertion_depth'] * 1e3:.1f} mm, {r['duration']:.1f} s "
                f"({r['reason']})")
    return (f"trial {rec['trial']}: true error {m['true_error'] * 1e3:.3f} mm, sensed "
            f"{m['sensed_error'] * 1e3:.3f} mm, {m['insertion_time']:.1f} s ({r['reason']})")


def parse_trials(text, n):
    if not text:
        return list(range(1, n + 1))
    out = []
    for part in text.split(','):
        lo, _, hi = part.partition('-')
        out += list(range(int(lo), int(hi or lo) + 1))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(prog='run_experiment', description=__doc__.split('\n\n')[0])
    ap.add_argument('experiment', help='name in config/experiments/ or a YAML file')
    ap.add_argument('--out', type=Path,
                    help='results folder (default ./results/NAME-YYYYmmdd-HHMMSS, in the working '
                         'directory)')
    ap.add_argument('--trials', help='which trials, e.g. 1,3-5 (default all)')
    ap.add_argument('--domain', type=int,
                    help='ROS domain (default $ROS_DOMAIN_ID, else 42 for the graphs started here '
                         'and 0, as bringup, with --running-graph)')
    ap.add_argument('--running-graph', action='store_true',
                    help='use the graph already up (bringup sim|rig), with an operator prompt on '
                         'stdin before each trial')
    args = ap.parse_args(argv)
    if args.domain is None:
        env = int(os.environ.get('ROS_DOMAIN_ID', '0') or 0)
        args.domain = env if env or args.running_graph else 42
    # SIGTERM stops the graph as Ctrl-C does
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    try:
        exp = load(experiment_path(args.experiment))
    except ConfigError as exc:
        sys.exit(f'run_experiment: {exc}')
    out = args.out or Path('results') / f"{exp.name}-{time.strftime('%Y%m%d-%H%M%S')}"
    trials = list(exp.trials())
    chosen = parse_trials(args.trials, len(trials))
    print(f'{exp.title}: {len(chosen)} trial(s) -> {out}', flush=True)
    if args.running_graph:
        chosen_trials = [t for t in trials if t[0] in chosen]
        return run_on_graph(exp, chosen_trials, out, args.domain, len(trials))
    started = time.monotonic()
    records = []
    for number, goal, _, seed in trials:
        if number not in chosen:
            continue
        rec = run_trial(exp, number, goal, seed, out / f'trial_{number:02d}', args.domain,
                        len(trials), started)
        print(trial_line(rec), flush=True)
        records.append(rec)
    summary = report.write(out, exp, records)
    print(summary, flush=True)
    return 0


def run_on_graph(exp, trials, out: Path, domain_id, total, stdin=sys.stdin) -> int:
    """Run the trials on the graph already up, each after the operator's go; the exit status."""
    ignored = [k for k in ('plant', 'controller', 'estimator', 'driver') if getattr(exp, k)]
    if ignored:
        print(f"  the running graph's parameters apply: the experiment's {', '.join(ignored)} "
              'settings are not', flush=True)
    client = TrialClient(domain_id)
    started = time.monotonic()
    records = []
    try:
        client.wait_ready(60.0)
        for number, goal, _, _ in trials:
            rec = run_trial_on_graph(number, goal, out / f'trial_{number:02d}', client, domain_id,
                                     total, started, stdin)
            print(trial_line(rec), flush=True)
            records.append(rec)
    except (EOFError, TimeoutError, RuntimeError, KeyboardInterrupt) as exc:
        print(f"run_experiment: {exc or 'interrupted'}; {len(records)} of {len(trials)} trial(s) "
              f'run, in {out}', flush=True)
        return 130 if isinstance(exc, KeyboardInterrupt) else 1
    finally:
        client.close()
    if records and all(r['metrics'] is not None for r in records):
        print(report.write(out, exp, records), flush=True)
    return 0


def report_main(argv=None):
    """experiment_report DIR: the report and plots again, from DIR's bags and trial files."""
    ap = argparse.ArgumentParser(prog='experiment_report')
    ap.add_argument('results', type=Path)
    ap.add_argument('--experiment', help='experiment name or file (default: from the folder name)')
    args = ap.parse_args(argv)
    name = args.experiment or args.results.name.rsplit('-', 2)[0]
    exp = load(experiment_path(name))
    goals = {n: g for n, g, _, _ in exp.trials()}
    records = []
    for trial in sorted(args.results.glob('trial_*/trial.yaml')):
        rec = yaml.safe_load(trial.read_text())
        rec['metrics'] = metrics_of(trial.parent / 'bag', goals[rec['trial']]).as_dict()
        records.append(rec)
    print(report.write(args.results, exp, records))
    return 0
