"""
Table I, or seeded targets, through the whole graph: needle effects and estimator states.

Effects (sim plant): torsional windup reaching 45 deg at 100 mm, a true
curvature 20 % over the one the controller and the estimator are configured
with, each alone and both. States (estimator), as the offline effects study
has them (estimator_study.py): the windup state with that limit and the
curvature state (prior sigma 2 1/m); or the same with the windup limit
estimated online from a guess of 30 +- 20 deg, as a rig that does not know
its tissue's windup would run. The same targets and tracker seeds run in
each variant; the table gives per variant the mean and worst true final
error, the roll error p95 of the valid tip states over the insertions, and
the curvature estimate's worst relative error from 40 mm of insertion on.
``--targets seeded`` replaces the experiment's targets with ``--count`` drawn
by ``--target-seed`` (seeded_targets.py), its plant and gains kept. Trials
already recorded in the results folder are kept, so an interrupted run goes
on where it stopped when started again with the same ``--out``.

    effects_experiment [--out DIR] [--trials 1,3-5] [--variants 1,3-5]
                       [--targets table1|seeded [--count 9] [--target-seed 18]]
"""
import argparse
import dataclasses
from pathlib import Path
import shutil
import time

from needle_controller.laws import SlidingModeLaw
from needle_estimator.estimator_study import CURVATURE_OFFSET, CURVATURE_SIGMA, LIMIT_SIGMA, \
    WINDUP
import numpy as np
import yaml

from .experiment_config import Goal, load
from .run_experiment import experiment_path, parse_trials, run_trial, trial_line
from .seeded_targets import seeded_targets
from .trial_analysis import estimate_errors, read_bag

#: The plant's effects of each variant: windup, the true k off the configured one, or both.
EFFECTS = {'effects off': (), 'windup only': ('windup',), 'k 20 % over only': ('curvature',),
           'effects on': ('windup', 'curvature')}
#: The estimator's overrides of each variant: no states, the windup limit known, or estimated.
STATES = {'states off': {},
          'states on': {'windup_at_100mm': float(WINDUP),
                        'curvature_sigma': float(CURVATURE_SIGMA)},
          'states on, limit estimated': {'windup_at_100mm': float(np.radians(30.0)),
                                         'windup_limit_sigma': float(LIMIT_SIGMA),
                                         'curvature_sigma': float(CURVATURE_SIGMA)}}
VARIANTS = tuple((effects, states) for effects in EFFECTS for states in STATES)


def variant(exp, effects: str, states: str):
    """Return ``exp`` with the plant's ``effects`` and the estimator's ``states``."""
    plant = dict(exp.plant)
    if 'windup' in EFFECTS[effects]:
        plant['disturbance.windup_at_100mm'] = float(WINDUP)
    if 'curvature' in EFFECTS[effects]:
        plant['true_curvature'] = float((1.0 + CURVATURE_OFFSET) * plant['true_curvature'])
    estimator = dict(exp.estimator, **STATES[states])
    return dataclasses.replace(exp, plant=plant, estimator=estimator)


def with_seeded_targets(exp, count: int, seed: int):
    """Return ``exp`` with ``count`` seeded targets for its controller's k and law (19) gains."""
    c = exp.controller
    sign = c.get('law') == 'sign'                   # law (5): no boundary layer
    missing = {'lambda1', 'lambda2', 'curvature', *(() if sign else ('epsilon',))} - set(c)
    if missing:
        raise SystemExit(f"{exp.name}: seeded targets need the controller's "
                         f"{', '.join(sorted(missing))} in the experiment file")
    law = SlidingModeLaw(c['lambda1'], c['lambda2'], 0.0 if sign else c['epsilon'])
    goals = tuple(Goal(target=tuple(float(v) for v in e))
                  for e in seeded_targets(count, seed, c['curvature'], law))
    return dataclasses.replace(exp, name=f'{exp.name}-seeded-{seed}', goals=goals)


def folder_name(name: str) -> str:
    """Return a variant's folder name: its parts joined by '_', words by '-'."""
    return name.replace(', ', '_').replace(' ', '-')


def recorded(folder: Path, goal):
    """Return the trial record in ``folder`` (None if cut or absent); a goal changed is refused."""
    done = folder / 'trial.yaml'
    if not done.exists():
        return None
    record = yaml.safe_load(done.read_text())
    if record['goal'].get('target') != list(goal.target):
        raise SystemExit(f"{done}: recorded for target {record['goal'].get('target')} m, not "
                         f'{list(goal.target)} m: another --out for other targets')
    return record


def summary(records, folders) -> dict:
    """Return one variant's figures from its trial records and bags (the module's docstring)."""
    errors = np.array([r['metrics']['true_error'] for r in records])
    rolls, curvatures = zip(*(estimate_errors(read_bag(f / 'bag')) for f in folders))
    roll = np.concatenate(rolls)
    curvature = np.concatenate(curvatures)
    return {'mean': float(errors.mean()), 'worst': float(errors.max()),
            'roll_p95': float(np.percentile(roll, 95)) if len(roll) else float('nan'),
            'curvature_worst': float(np.abs(curvature).max()) if len(curvature) else float('nan'),
            'trials': len(records)}


def table(rows) -> str:
    """Return the variants side by side as Markdown, in millimetres and degrees for the reader."""
    lines = ['| variant | trials | mean true error [mm] | worst [mm] | roll error p95 [deg] '
             '| worst k error from 40 mm [%] |', '|---|---|---|---|---|---|']
    for name, s in rows:
        lines.append(f"| {name} | {s['trials']} | {s['mean'] * 1e3:.3f} | {s['worst'] * 1e3:.3f} "
                     f"| {np.degrees(s['roll_p95']):.2f} | {s['curvature_worst'] * 100:.2f} |")
    return '\n'.join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(prog='effects_experiment', description=__doc__.split('\n\n')[0])
    ap.add_argument('--experiment', default='table1', help='name in config/experiments/ or file')
    ap.add_argument('--out', type=Path, help='results folder (default ./results/effects-DATE)')
    ap.add_argument('--trials', help='which trials, e.g. 1,3-5 (default all)')
    ap.add_argument('--variants', help='which variants, e.g. 1,3-5, of: ' + '; '.join(
        f'{i} {e}, {s}' for i, (e, s) in enumerate(VARIANTS, 1)).replace('%', '%%')
        + ' (default all)')
    ap.add_argument('--targets', choices=('table1', 'seeded'), default='table1',
                    help="the experiment's targets (default), or seeded ones (seeded_targets.py)")
    ap.add_argument('--count', type=int, default=9, help='seeded targets (default 9)')
    ap.add_argument('--target-seed', type=int, default=18, help='their seed (default 18)')
    ap.add_argument('--domain', type=int, default=42)
    args = ap.parse_args(argv)
    variants = parse_trials(args.variants, len(VARIANTS))
    if not all(1 <= v <= len(VARIANTS) for v in variants):
        ap.error(f'--variants {args.variants}: each must be in 1-{len(VARIANTS)}')
    base = load(experiment_path(args.experiment))
    if args.targets == 'seeded':
        base = with_seeded_targets(base, args.count, args.target_seed)
        for i, g in enumerate(base.goals, 1):
            print(f'target {i}: {np.round(np.array(g.target) * 1e3, 2)} mm', flush=True)
    out = args.out or Path('results') / f"effects-{time.strftime('%Y%m%d-%H%M%S')}"
    trials = list(base.trials())
    chosen = parse_trials(args.trials, len(trials))
    started = time.monotonic()
    rows = []
    for v in variants:
        effects, states = VARIANTS[v - 1]
        name = f'{effects}, {states}'
        exp = variant(base, effects, states)
        records, folders = [], []
        for number, goal, _, seed in trials:
            if number not in chosen:
                continue
            folder = out / folder_name(name) / f'trial_{number:02d}'
            record = recorded(folder, goal)     # a run started again keeps the trials it has
            if record is None:
                shutil.rmtree(folder, ignore_errors=True)   # and runs a cut trial afresh
                record = run_trial(exp, number, goal, seed, folder, args.domain, len(trials),
                                   started)
            records.append(record)
            folders.append(folder)
            print(f'{name}: {trial_line(records[-1])}', flush=True)
        rows.append((name, summary(records, folders)))
    text = table(rows)
    (out / 'effects.md').write_text(text + '\n')
    print(text, flush=True)
    return 0
