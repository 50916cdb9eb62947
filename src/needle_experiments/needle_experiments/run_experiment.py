"""run_experiment: run an experiment of config/experiments/ against the sim plant.

    run_experiment NAME|FILE [--out DIR] [--trials 1,3-5] [--domain N]

Per trial: writes the parameter files, starts the graph (four node processes)
and the recorder, waits for a valid tip state, sends the Steer goal, prints
progress, stops the graph, computes the trial's figures from its bag, and
writes results: DIR/trial_NN/{bag, params, logs, trial.yaml}, then the
per-trial CSV, the Markdown report with the paper's table beside ours, and the
plots (report.py). ``experiment_report DIR`` rebuilds the report from the bags.
"""
import argparse
import os
import signal
import sys
import time
from pathlib import Path

import yaml

from needle_bringup import profiles
from needle_common.param_spec import ConfigError
from sim_plant.can_server import free_port, url

from . import report
from .experiment_config import load
from .graph import Graph, write_params
from .trial_analysis import point_metrics, read_bag, trajectory_metrics
from .trial_client import TrialClient, goal_message

COAST = 0.5   # s recorded after the goal ends, so the bag holds the needle at rest


def experiment_path(name) -> Path:
    """A YAML file as given, or an installed experiment (config/experiments/NAME.yaml) by name."""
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
        rec['moving'] = {'displacement': list(goal.moving.displacement), 'start': goal.moving.start,
                         'duration': goal.moving.duration}
    return rec


def metrics_of(bag_path, goal):
    bag = read_bag(bag_path)
    if goal.trajectory is not None:
        return trajectory_metrics(bag, goal.trajectory)
    return point_metrics(bag, goal.target)


def run_trial(exp, number, goal, seed, folder: Path, domain_id, total, started) -> dict:
    port = free_port()
    params = write_params(folder / 'params', trial_overrides(exp, goal, seed, port))
    graph = Graph(params, domain_id, folder / 'logs', bag=folder / 'bag')
    client = TrialClient(domain_id)
    last = [0.0]

    def progress(fb):
        now = time.monotonic()
        if now - last[0] >= 1.0:
            last[0] = now
            print(f'  trial {number} of {total}  {now - started:6.1f} s  depth {fb.insertion_depth * 1e3:5.1f} mm'
                  f'  error {fb.error_norm * 1e3:6.2f} mm', flush=True)
    try:
        client.wait_ready(60.0, alive=lambda: not graph.dead(), recorded=TrialClient.RECORDED)
        result = client.run(goal_message(goal), progress)
        time.sleep(COAST)
    finally:
        client.close()
        codes = graph.stop()
    record = {'trial': number, 'seed': seed, 'goal': goal_record(goal),
              'result': {'reason_code': result.reason_code, 'reason': result.reason,
                         'final_error_norm': result.final_error_norm, 'insertion_depth': result.insertion_depth,
                         'duration': result.duration},
              'exit_codes': codes}
    record['metrics'] = metrics_of(folder / 'bag', goal).as_dict()
    (folder / 'trial.yaml').write_text(yaml.safe_dump(record, sort_keys=False))
    return record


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
    ap.add_argument('--domain', type=int, default=int(os.environ.get('ROS_DOMAIN_ID', '0') or 0) or 42)
    args = ap.parse_args(argv)
    signal.signal(signal.SIGTERM, signal.default_int_handler)   # SIGTERM stops the graph as Ctrl-C does
    try:
        exp = load(experiment_path(args.experiment))
    except ConfigError as exc:
        sys.exit(f'run_experiment: {exc}')
    out = args.out or Path('results') / f"{exp.name}-{time.strftime('%Y%m%d-%H%M%S')}"
    trials = list(exp.trials())
    chosen = parse_trials(args.trials, len(trials))
    print(f'{exp.title}: {len(chosen)} trial(s) -> {out}', flush=True)
    started = time.monotonic()
    records = []
    for number, goal, _, seed in trials:
        if number not in chosen:
            continue
        rec = run_trial(exp, number, goal, seed, out / f'trial_{number:02d}', args.domain, len(trials), started)
        m = rec['metrics']
        print(f"trial {number}: true error {m['true_error'] * 1e3:.3f} mm, sensed {m['sensed_error'] * 1e3:.3f} mm, "
              f"{m['insertion_time']:.1f} s ({rec['result']['reason']})", flush=True)
        records.append(rec)
    summary = report.write(out, exp, records)
    print(summary, flush=True)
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
