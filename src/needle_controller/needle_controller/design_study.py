"""
Offline design tool: the Section VI bound study (Fig. 2), the Fig. 3 tracking run, the refusal.

    design_study --runs 1000 --seed 1 --out DIR [--step 1/16] [--convergence]
    design_study --fig3 --out DIR [--rate 20000] [--convergence]
    design_study --torus [--targets 400] [--seed 1] [--shell 0.02] [--max-insertion 0.15]

Prints the figures (mm in the report, SI in the code) and writes the PNG plots
(not for ``--torus``).
"""
import argparse
from fractions import Fraction
from pathlib import Path
import time

import numpy as np

from .bound_study import run_study
from .error_bound import beta1
from .torus_study import run_torus_study
from .tracking_study import run_fig3


def _fraction(text):
    value = float(Fraction(text))
    if not 0 < value <= 1:
        raise argparse.ArgumentTypeError(f'step must be in (0, 1], got {text}')
    return value


def _pyplot():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def report_study(args):
    res = run_study(args.runs, args.seed, args.step)
    worst = np.argmax(np.where(res.checked, res.error / res.bound, -np.inf))
    print(f'Section VI study: {args.runs} runs, seed {args.seed}, law (5), k in [1, 20] /m, '
          f'lambda1 = 10 mm/s, lambda_bar in [1, 100]; events bracketed every {args.step:g} '
          f'rotation period and bisected; stopped at the e_z = 0 crossing')
    print(f'  runs violating beta_1 (14): {res.violations} of {int(res.checked.sum())} checked '
          f'({int((~res.checked).sum())} with lambda_bar <= 1, where (14) gives no bound)')
    print(f'  largest actual/beta_1: {res.max_ratio:.4f} (k = {res.k[worst]:.2f} /m, '
          f'lambda_bar = {res.lambda_bar[worst]:.2f}, '
          f'final error {res.error[worst] / res.k[worst] * 1e3:.3f} mm)')
    print(f'  median actual/beta_1: {np.median(res.error / res.bound):.4f}; '
          f'phases per run <= {res.phases.max()}')
    print(f'  simulation runtime: {res.runtime:.3f} s')
    if args.convergence:
        half = run_study(args.runs, args.seed, args.step / 2)
        change = abs(half.max_ratio - res.max_ratio) / res.max_ratio
        print(f'  convergence, step {args.step / 2:g}: violations {half.violations}, largest '
              f'ratio {half.max_ratio:.4f} (relative change {change:.1e}), max |change of '
              f'k||e|||| {np.max(np.abs(half.error - res.error)):.1e}, runtime {half.runtime:.3f} '
              's')
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    lam = np.geomspace(1.05, 100, 400)
    ax.loglog(res.lambda_bar, res.error, '.', ms=3, label=f'simulated, {args.runs} runs')
    ax.loglog(lam, beta1(lam), 'r-', label=r'bound $\beta_1$ (14)')
    ax.set(xlabel=r'$\bar\lambda = \lambda_2 / (k \lambda_1)$', ylabel=r'minimum error $k\|e\|$',
           title='Fig. 2: error bound vs. simulation (law 5)', xlim=(1, 100))
    ax.grid(True, which='both', alpha=0.3)
    ax.legend()
    return _save(fig, args.out / 'fig2_error_bound.png')


def _fig3(rate):
    start = time.perf_counter()
    res = run_fig3(rate=rate)
    return res, res.figures(), time.perf_counter() - start


def report_fig3(args):
    res, figures, runtime = _fig3(args.rate)
    t_max = res.t[np.argmax(res.kappa_ratio >= 1)]
    print(f'Fig. 3 tracking: law (22), lambda1 = 5 mm/s, lambda2 = 2 pi rad/s, k_p = 0.5 /s, '
          f'epsilon = 1 deg, k = 10 /m, path (23); continuous-time loop, Heun steps of '
          f'1/{args.rate:g} s, runtime {runtime:.1f} s')
    print(f'  initial misalignment of the path tangent: '
          f'{np.degrees(np.arctan2(0.012, 0.150)):.1f} deg; peak u1 {res.u1_peak * 1e3:.1f} mm/s')
    print(f'  error starts to grow (last time within the stationary bound beta_1/k = '
          f'{res.bound * 1e3:.3f} mm): t = {figures["growth onset t [s]"]:.2f} s, kappa/k = '
          f'{figures["growth onset kappa/k"]:.3f} (paper: about 0.75)')
    print(f'  error above 1 mm for good from t = {figures["above 1 mm from t [s]"]:.2f} s, '
          f'kappa/k = {figures["above 1 mm from kappa/k"]:.3f}; kappa/k reaches 1 at '
          f't = {t_max:.2f} s; error at 16 s {figures["error at 16 s [m]"] * 1e3:.3f} mm, '
          f'final error {figures["final error [m]"] * 1e3:.1f} mm')
    if args.convergence:
        _, half, half_runtime = _fig3(2 * args.rate)
        change = {name: abs(half[name] - value) / abs(value) for name, value in figures.items()}
        worst = max(change, key=change.get)
        print(f'  convergence, step halved (1/{2 * args.rate:g} s, runtime {half_runtime:.1f} s): '
              f'largest relative change {change[worst]:.2%} ({worst}); '
              + ', '.join(f'{name} {half[name]:.4g} ({change[name]:.2%})' for name in half))
    plt = _pyplot()
    fig = plt.figure(figsize=(11, 4.8))
    ax = fig.add_subplot(1, 2, 1, projection='3d')
    ax.plot(*(res.p_d * 1e3).T, 'r-', label='desired (23)')
    ax.plot(*(res.p * 1e3).T, 'b-', lw=0.8, label='needle tip')
    ax.set(xlabel='x [mm]', ylabel='y [mm]', zlabel='z [mm]', title='Fig. 3: path')
    ax.legend()
    ax = fig.add_subplot(1, 2, 2)
    ax.semilogy(res.t, res.error * 1e3, 'b-', lw=0.8, label=r'$\|e\|$')
    ax.axhline(res.bound * 1e3, color='k', ls='--', lw=0.8, label=r'stationary bound $\beta_1/k$')
    ax.axvline(figures['growth onset t [s]'], color='g', ls=':',
               label=f"growth onset, kappa/k = {figures['growth onset kappa/k']:.2f}")
    ax.set(xlabel='t [s]', ylabel='tracking error [mm]', title='error and desired curvature')
    ax.legend(loc='upper left', fontsize=8)
    twin = ax.twinx()
    twin.plot(res.t, res.kappa_ratio, 'r-', lw=0.8)
    twin.set_ylabel(r'$\kappa / k$', color='r')
    fig.tight_layout()
    return _save(fig, args.out / 'fig3_tracking.png')


def report_torus(args):
    res = run_torus_study(args.targets, args.seed, args.shell, args.max_insertion)
    r = 1 / res.k
    within = (f', ideal insertion <= {args.max_insertion * 1e3:.0f} mm'
              if np.isfinite(args.max_insertion) else '')
    print(f'Refusal near the torus (6): {args.targets} targets uniform within {args.shell:g} / k '
          f'= {args.shell * r * 1e3:.2f} mm outside its surface, e_z > 0{within}, '
          f'seed {args.seed}; law (19), lambda1 = 5 mm/s, lambda2 = 2 pi rad/s, epsilon = 10 deg, '
          f'k = {res.k:.4g} /m, 1 kHz offline loop to the e_z = 0 crossing; '
          f'beta_1 / k = {res.bound * 1e3:.4f} mm')
    print(f'  {"check":<34}{"accepted":>9}{"above beta_1/k":>16}{"worst final/bound":>19}')
    for name, accepted in (('(6) at t = 0', np.ones_like(res.accepted)),
                           ('(6) after the alignment turn', res.accepted)):
        print(f'  {name:<34}{int(accepted.sum()):>9}{int((res.above & accepted).sum()):>16}'
              f'{res.ratio[accepted].max():>19.3f}')
    refused = ~res.accepted
    reasons = ', '.join(f'{n} {int((res.refusal == n).sum())}'
                        for n in np.unique(res.refusal[refused]))
    print(f'  refused: {int(refused.sum())} ({reasons}), of which '
          f'{int((res.above & refused).sum())} end above beta_1/k; largest initial clearance '
          f'refused {res.clearance[refused].max(initial=0) * 1e3:.3f} mm, smallest accepted '
          f'{res.clearance[res.accepted].min() * 1e3:.4f} mm')
    print(f'  simulation runtime: {res.runtime:.1f} s')


def _save(fig, path):
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    print(f'  wrote {path}')
    return path


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--runs', type=int, default=1000)
    parser.add_argument('--seed', type=int, default=1)
    parser.add_argument('--step', type=_fraction, default=1 / 16,
                        help='event bracketing grid, fraction of a rotation period 2 pi/q '
                             '(e.g. 1/16)')
    parser.add_argument('--convergence', action='store_true',
                        help='rerun with step/2 (with --fig3: at twice the rate) and compare')
    parser.add_argument('--fig3', action='store_true',
                        help='run the Fig. 3 tracking simulation instead')
    parser.add_argument('--torus', action='store_true',
                        help='check and simulate targets just outside the torus (6) instead')
    parser.add_argument('--targets', type=int, default=400, help='--torus: number of targets')
    parser.add_argument('--shell', type=float, default=0.02,
                        help='--torus: largest distance outside the torus surface, times 1/k')
    parser.add_argument('--max-insertion', type=float, default=np.inf,
                        help='--torus: only targets whose ideal insertion is at most this [m]')
    parser.add_argument('--rate', type=float, default=20_000.0,
                        help='Fig. 3 integration steps per second (Heun on SE(3))')
    parser.add_argument('--out', type=Path, default=Path('.'))
    args = parser.parse_args(argv)
    (report_fig3 if args.fig3 else report_torus if args.torus else report_study)(args)


if __name__ == '__main__':
    main()
