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
from needle_common.conversions import stamp_to_sec, xyz
import numpy as np

from .paths import trajectory_from
from .trial_analysis import (moving_commands, point_errors, read_bag, target_motion,
                             tracking_errors, trajectory_start)

matplotlib.use('Agg')
from matplotlib.lines import Line2D  # noqa: E402, I100  (after the backend is chosen)
import matplotlib.pyplot as plt  # noqa: E402, I100

MM = 1e3


def _mm(v):
    return '-' if v is None else f'{v * MM:.2f}'


def write_csv(path: Path, records):
    fields = ['trial', 'seed', 'target_x_m', 'target_y_m', 'target_z_m', 'paper_error_m',
              'true_error_m',
              'sensed_error_m', 'insertion_time_s', 'insertion_depth_m', 'target_displacement_m',
              'rms_true_tracking_m', 'rms_sensed_tracking_m', 'invalid_tip_states',
              'stop_reason']
    with path.open('w', newline='') as f:
        w = csv.writer(f)
        w.writerow(fields)
        for r in records:
            m, g = r['metrics'], r['goal']
            target = g.get('target') or [None] * 3
            w.writerow([r['trial'], r['seed'], *target, g.get('paper_error'), m['true_error'],
                        m['sensed_error'],
                        m['insertion_time'], m['insertion_depth'], m['target_displacement'],
                        m['rms_true_tracking'], m['rms_sensed_tracking'],
                        m.get('invalid_tip_states', 0.0), r['result']['reason']])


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


#: Saved figure formats: a 300 dpi PNG for viewing, a PDF (vector) for a paper.
DPI = 300
FORMATS = ('png', 'pdf')


def _colours(records):
    """One colour per trial, the same in every figure."""
    cmap = plt.get_cmap('tab10')
    return {r['trial']: cmap(i % 10) for i, r in enumerate(records)}


def _to_scale(ax, points):
    """3-D axes with one scale on all three: the box has the data's proportions."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    pad = 0.05 * max(hi - lo)
    lo, hi = lo - pad, hi + pad
    ax.set(xlim=(lo[0], hi[0]), ylim=(lo[1], hi[1]), zlim=(lo[2], hi[2]))
    ax.set_box_aspect(hi - lo)


def _style_legend(ax, entries, **kw):
    """Add proxy legend entries (label, Line2D keyword arguments) after the per-trial ones."""
    handles, labels = ax.get_legend_handles_labels()
    for label, style in entries:
        handles.append(Line2D([], [], **style))
        labels.append(label)
    ax.legend(handles, labels, **kw)


def _target_of(bag, record, fallback):
    """Return the trial's true target [m] at its end (the goal's, or the moving target's last)."""
    if bag[topics.TARGET_TRUTH]:
        return xyz(bag[topics.TARGET_TRUTH][-1].point)
    return np.asarray(record['goal'].get('target') or fallback)


def plots(out: Path, records, bags) -> list:
    """
    Plot the paper's figures for these trials; return the PNG paths (a PDF beside each).

    ``bags``: {trial: read_bag(...) of its bag}.
    """
    colour = _colours(records)
    made = []
    fig = plt.figure(figsize=(7, 7))
    ax = fig.add_subplot(projection='3d')
    every = []
    for r in records:
        bag, c = bags[r['trial']], colour[r['trial']]
        p = np.array([xyz(m.pose.position) for m in bag[topics.GROUND_TRUTH]]) * MM
        s = np.array([xyz(m.pose.position) for m in bag[topics.TIP_STATE]
                      if m.valid]).reshape(-1, 3) * MM
        target = _target_of(bag, r, p[-1] / MM) * MM
        ax.plot(*p.T, color=c, lw=1.2, label=f"trial {r['trial']}")
        ax.plot(*s.T, color=c, ls=':', lw=0.8)
        ax.scatter(*target, s=50, facecolors='none', edgecolors=c)
        ax.text(*target, f"  T{r['trial']}", color=c, fontsize=7)
        every += [p, target[None]]
    _to_scale(ax, np.vstack(every))
    ax.set(xlabel='x (mm)', ylabel='y (mm)', zlabel='z (mm)',
           title='Tip paths and targets (cf. Fig. 5), axes to scale')
    _style_legend(ax, [('true tip', {'color': '0.3', 'lw': 1.2}),
                       ('sensed (filtered)', {'color': '0.3', 'ls': ':', 'lw': 0.8}),
                       ('target Tn of trial n',
                        {'color': '0.3', 'marker': 'o', 'ls': '', 'mfc': 'none'})],
                  loc='upper left', fontsize=7, ncol=2)
    made.append(_save(fig, out / 'fig5_tip_paths'))

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for r in records:
        bag, c = bags[r['trial']], colour[r['trial']]
        if 'trajectory' in r['goal']:
            tr = trajectory_from(r['goal']['trajectory'])
            t, e = tracking_errors(bag, tr)
            t2, e2 = tracking_errors(bag, tr, topics.TIP_STATE)
            stop = tr.duration
        elif not len(moving_commands(bag)):
            continue                            # refused before any motion: nothing to plot
        else:
            t, e, t2, e2, stop = point_errors(bag, r['goal']['target'])
        ax.plot(t, e * MM, color=c, lw=1, label=f"trial {r['trial']}")
        ax.plot(t2, e2 * MM, color=c, ls=':', lw=1)
        ax.axvline(stop, color=c, ls='--', lw=0.6)
    title = ('Tracking error against time (cf. Fig. 7)' if any('trajectory' in r['goal']
                                                               for r in records)
             else 'Error against time (cf. Fig. 7; |e| of eq. 2, to the target)')
    ax.set(xlabel='time since the start of the insertion (s)', ylabel='error (mm)',
           yscale='log', title=title)
    _style_legend(ax, [('true', {'color': '0.3', 'lw': 1}),
                       ('sensed', {'color': '0.3', 'ls': ':', 'lw': 1}),
                       ('end of the insertion', {'color': '0.3', 'ls': '--', 'lw': 0.6})],
                  fontsize=7, ncol=3)
    made.append(_save(fig, out / 'fig7_error_vs_time'))

    traj = [r for r in records if 'trajectory' in r['goal']]
    if traj:
        fig = plt.figure(figsize=(7, 7))
        ax = fig.add_subplot(projection='3d')
        for r in traj:
            bag, tr, c = bags[r['trial']], trajectory_from(r['goal']['trajectory']), \
                colour[r['trial']]
            d = tr.position(tr.times()) * MM
            p = np.array([xyz(m.pose.position) for m in bag[topics.GROUND_TRUTH]
                          if trajectory_start(bag) <= stamp_to_sec(m.header.stamp)]) * MM
            ax.plot(*d.T, color=c, lw=2.5, alpha=0.4, label=f"trial {r['trial']}")
            ax.plot(*p.T, color=c, lw=1)
        ax.set(xlabel='x (mm)', ylabel='y (mm)', zlabel='z (mm)',
               title='Desired and actual trajectory (cf. Fig. 6; x and y magnified)')
        _style_legend(ax, [('desired p_d(t), eq. 24', {'color': '0.3', 'lw': 2.5, 'alpha': 0.4}),
                           ('actual (true tip)', {'color': '0.3', 'lw': 1})], fontsize=7)
        made.append(_save(fig, out / 'fig6_trajectory'))

    moving = [r for r in records if 'moving' in r['goal']]
    if moving:
        fig, ax = plt.subplots(figsize=(7, 4))
        for r in moving:
            t, d, stop = target_motion(bags[r['trial']])
            c = colour[r['trial']]
            ax.plot(t, d * MM, color=c, label=f"trial {r['trial']}")
            ax.axvline(stop, color=c, ls='--', lw=0.6)
        ax.set(xlabel='time since the start of the insertion (s)',
               ylabel='target displacement (mm)', title='Target motion (cf. Fig. 8)')
        _style_legend(ax, [('end of the insertion', {'color': '0.3', 'ls': '--', 'lw': 0.6})],
                      fontsize=8)
        made.append(_save(fig, out / 'fig8_target_motion'))
    return made


def _save(fig, stem: Path) -> Path:
    """Save ``fig`` as stem.png (DPI) and stem.pdf; return the PNG's path."""
    fig.tight_layout()
    for ext in FORMATS:
        fig.savefig(stem.with_suffix(f'.{ext}'), dpi=DPI)
    plt.close(fig)
    return stem.with_suffix('.png')


def write(out: Path, exp, records, bags=None) -> str:
    """
    CSV, report.md and plots into ``out``; returns the text to print.

    ``bags`` as :func:`plots` takes them; default: read from out/trial_NN/bag.
    """
    out.mkdir(parents=True, exist_ok=True)
    records = sorted(records, key=lambda r: r['trial'])
    if bags is None:
        bags = {r['trial']: read_bag(out / f"trial_{r['trial']:02d}" / 'bag') for r in records}
    write_csv(out / 'trials.csv', records)
    text = markdown(exp, records)
    made = plots(out, records, bags)
    text += '\n' + '\n'.join(f'![{p.stem}]({p.name}) ([PDF]({p.stem}.pdf))' for p in made) + '\n'
    (out / 'report.md').write_text(text)
    return markdown(exp, records) + f'\nReport: {out / "report.md"}'
