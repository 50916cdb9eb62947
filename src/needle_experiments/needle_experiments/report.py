"""
Results of an experiment: per-trial CSV, Markdown report beside the paper, plots.

Millimetres here only (human-facing); the CSV keeps SI units with the unit
in each column name. Plots follow the paper's figures: 3-D tip paths with
the targets (Fig. 5), desired against actual trajectory (Fig. 6), error
against time (Fig. 7), target motion (Fig. 8).
"""
import csv
from pathlib import Path

import matplotlib
from needle_common import topics
from needle_common.conversions import xyz
import numpy as np

from .paths import trajectory_from
from .trial_analysis import read_bag, series, tracking_errors, trajectory_start

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402, I100  (after the backend is chosen)

MM = 1e3


def _mm(v):
    return '-' if v is None else f'{v * MM:.2f}'


def write_csv(path: Path, records):
    fields = ['trial', 'seed', 'target_x_m', 'target_y_m', 'target_z_m', 'paper_error_m',
              'true_error_m',
              'sensed_error_m', 'insertion_time_s', 'insertion_depth_m', 'target_displacement_m',
              'rms_true_tracking_m', 'rms_sensed_tracking_m', 'stop_reason']
    with path.open('w', newline='') as f:
        w = csv.writer(f)
        w.writerow(fields)
        for r in records:
            m, g = r['metrics'], r['goal']
            target = g.get('target') or [None] * 3
            w.writerow([r['trial'], r['seed'], *target, g.get('paper_error'), m['true_error'],
                        m['sensed_error'],
                        m['insertion_time'], m['insertion_depth'], m['target_displacement'],
                        m['rms_true_tracking'], m['rms_sensed_tracking'], r['result']['reason']])


def markdown(exp, records) -> str:
    lines = [f'# {exp.title}', '',
             f'Experiment `{exp.name}`, seed {exp.seed}, {len(records)} trial(s); '
             'errors in mm; "true" is the simulated ground truth, "sensed" what the estimator '
             'believed (the paper reports the filtered, sensed error).', '']
    trajectory = any('trajectory' in r['goal'] for r in records)
    if trajectory:
        lines += ['| Trial | RMS true tracking error after 2 s | RMS sensed | final true error | '
                  'stop reason |',
                  '|---|---|---|---|---|']
        for r in records:
            m = r['metrics']
            lines.append(f"| {r['trial']} | {_mm(m['rms_true_tracking'])} | "
                         f"{_mm(m['rms_sensed_tracking'])} | {_mm(m['true_error'])} | "
                         f"{r['result']['reason']} |")
    else:
        moving = any('moving' in r['goal'] for r in records)
        head = '| Trial | Target (mm) |' + (' Target displacement (mm) |' if moving else '') + \
            (' Paper tip error | Our true error | Our sensed error | Insertion time (s) |'
             ' Stop reason |')
        lines += [head, '|' + '---|' * (head.count('|') - 1)]
        for r in records:
            m, g = r['metrics'], r['goal']
            target = ' '.join(f'{v * MM:g}' for v in g['target'])
            row = f"| {r['trial']} | [{target}] |" + (f" {_mm(m['target_displacement'])} |"
                                                      if moving else '')
            row += (f" {_mm(g.get('paper_error'))} | {_mm(m['true_error'])} | "
                    f"{_mm(m['sensed_error'])} | {m['insertion_time']:.1f} | "
                    f"{r['result']['reason']} |")
            lines.append(row)
        paper = [r['goal']['paper_error'] for r in records
                 if r['goal'].get('paper_error') is not None]
        lines += ['', f"Mean: paper {_mm(np.mean(paper)) if paper else '-'} mm, ours true "
                  f"{_mm(np.mean([r['metrics']['true_error'] for r in records]))} mm (max "
                  f"{_mm(np.max([r['metrics']['true_error'] for r in records]))} mm), ours sensed "
                  f"{_mm(np.mean([r['metrics']['sensed_error'] for r in records]))} mm."]
    return '\n'.join(lines) + '\n'


def plots(out: Path, records) -> list:
    """Plot the paper's figures for these trials; return the PNG paths."""
    bags = {r['trial']: read_bag(out / f"trial_{r['trial']:02d}" / 'bag') for r in records}
    made = []
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection='3d')
    for r in records:
        bag = bags[r['trial']]
        p = np.array([xyz(m.pose.position) for m in bag[topics.GROUND_TRUTH]]) * MM
        s = np.array([xyz(m.pose.position) for m in bag[topics.TIP_STATE]
                      if m.valid]).reshape(-1, 3) * MM
        ax.plot(p[:, 0], p[:, 1], p[:, 2], lw=1.2,
                label='true tip, a colour per trial' if r is records[0] else None)
        ax.plot(s[:, 0], s[:, 1], s[:, 2], 'k:', lw=0.8,
                label='sensed (filtered)' if r is records[0] else None)
        target = (xyz(bag[topics.TARGET_TRUTH][-1].point) * MM if bag[topics.TARGET_TRUTH]
                  else np.asarray(r['goal'].get('target') or p[-1] / MM) * MM)
        ax.scatter(*target, s=60, facecolors='none', edgecolors='r')
    ax.set(xlabel='x (mm)', ylabel='y (mm)', zlabel='z (mm)',
           title='Tip paths and targets (cf. Fig. 5)')
    ax.legend(loc='upper left', fontsize=8)
    made.append(_save(fig, out / 'fig5_tip_paths.png'))

    fig, ax = plt.subplots(figsize=(7, 4))
    for r in records:
        bag = bags[r['trial']]
        if 'trajectory' in r['goal']:
            tr = trajectory_from(r['goal']['trajectory'])
            t, e = tracking_errors(bag, tr)
            t2, e2 = tracking_errors(bag, tr, topics.TIP_STATE)
            ax.plot(t, e * MM, label=f"trial {r['trial']} true")
            ax.plot(t2, e2 * MM, ':', label=f"trial {r['trial']} sensed")
        else:
            t, e = series(bag[topics.CONTROLLER_STATUS], lambda m: m.error_norm)
            keep = np.isfinite(e) & (e > 0)
            if keep.any():
                ax.plot(t[keep] - t[keep][0], e[keep] * MM, lw=1, label=f"trial {r['trial']}")
    ax.set(xlabel='time (s)', ylabel='error (mm)', yscale='log',
           title='Error against time (cf. Fig. 7; point goals: sensed |e| of eq. 2)')
    ax.legend(fontsize=7, ncol=3)
    made.append(_save(fig, out / 'fig7_error_vs_time.png'))

    traj = [r for r in records if 'trajectory' in r['goal']]
    if traj:
        fig = plt.figure(figsize=(7, 6))
        ax = fig.add_subplot(projection='3d')
        for r in traj:
            bag, tr = bags[r['trial']], trajectory_from(r['goal']['trajectory'])
            d = tr.position(tr.times()) * MM
            p = np.array([xyz(m.pose.position) for m in bag[topics.GROUND_TRUTH]
                          if trajectory_start(bag)
                          <= m.header.stamp.sec + m.header.stamp.nanosec * 1e-9]) * MM
            ax.plot(*d.T, 'r', lw=2, label='desired p_d(t), eq. 24')
            ax.plot(*p.T, 'b', lw=1, label='actual (true tip)')
        ax.set(xlabel='x (mm)', ylabel='y (mm)', zlabel='z (mm)',
               title='Desired and actual trajectory (cf. Fig. 6)')
        ax.legend(fontsize=8)
        made.append(_save(fig, out / 'fig6_trajectory.png'))

    moving = [r for r in records if 'moving' in r['goal']]
    if moving:
        fig, ax = plt.subplots(figsize=(7, 4))
        for r in moving:
            bag = bags[r['trial']]
            t, p = series(bag[topics.TARGET_TRUTH], lambda m: xyz(m.point))
            ax.plot(t - t[0], np.linalg.norm(p - p[0], axis=1) * MM, label=f"trial {r['trial']}")
        ax.set(xlabel='time (s)', ylabel='target displacement (mm)',
               title='Target motion (cf. Fig. 8)')
        ax.legend(fontsize=8)
        made.append(_save(fig, out / 'fig8_target_motion.png'))
    return made


def _save(fig, path):
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write(out: Path, exp, records) -> str:
    """CSV, report.md and plots into ``out``; returns the text to print."""
    out.mkdir(parents=True, exist_ok=True)
    records = sorted(records, key=lambda r: r['trial'])
    write_csv(out / 'trials.csv', records)
    text = markdown(exp, records)
    made = plots(out, records)
    text += '\n' + '\n'.join(f'![{p.stem}]({p.name})' for p in made) + '\n'
    (out / 'report.md').write_text(text)
    return markdown(exp, records) + f'\nReport: {out / "report.md"}'
