"""
Acceptance study of the tip filter on seeded closed-loop simulations.

Each function returns the figures the tests assert on; ``main()`` prints them
all (``python -m needle_estimator.estimator_study``).  Tracker noise: per-axis
0.25 mm (3-D RMS 0.43 mm) and per-axis 0.3 deg of tangent tilt, 40 Hz; the
filter predicts at 100 Hz; steering is law (19) on the estimate.  The
effects study's truth is the simulated rig's needle (needle_model.needle_truth)
with torsional windup and a curvature away from the filter's.
"""
from dataclasses import dataclass

from needle_model.needle_truth import NeedleDisturbances
from needle_model.so3 import exp_so3, rot_z
import numpy as np
from scipy.stats import chi2

from .curvature_calibration import calibrate_curvature
from .noise import ProcessNoise
from .simulation import run_insertion, Scenario

TABLE_I = 1e-3 * np.array([[-20, -20, 85], [0, -20, 85], [20, -20, 85],
                           [-20, 0, 85], [0, 0, 85], [20, 0, 85],
                           [-20, 20, 85], [0, 20, 85], [20, 20, 85]], dtype=float)
_ALONG_MINUS_X = exp_so3(np.array([0.0, -np.pi / 2, 0.0]))
ORIENTATIONS = {                        # true initial tip frames in needle_base
    'along -x': _ALONG_MINUS_X,
    'upside down': exp_so3(np.array([np.pi, 0.0, 0.0])),
    'along -x, rolled 120 deg': _ALONG_MINUS_X @ rot_z(np.radians(120.0)),
    'random': exp_so3(np.array([2.1, -1.3, 0.7])),
}
EXACT_MODEL = ProcessNoise(0.0, 0.0, 0.0, 0.0, 0.0)   # truth exactly on model (1)
WINDUP = np.radians(45.0)      # rad at 100 mm: what some phantoms reach
CURVATURE_OFFSET = 0.2         # the true k relative to the configured one, less 1
CURVATURE_SIGMA = 2.0          # 1/m: the filter's prior on k (26 % of the default k)
LIMIT_SIGMA = np.radians(20.0)  # rad: the filter's prior on the windup limit, when estimated
KNOWN_ROLL_SIGMA = 0.05        # rad: the node's initial_roll_sigma (starting in needle_base)


def _rms(x):
    return float(np.sqrt(np.mean(np.square(x))))


def position_rms(log):
    """(estimate RMS, measurement RMS) [m], 3-D, over the whole log."""
    return _rms(log.position_error()), _rms(log.sample_error())


def roll_after(log, depth=0.02):
    """(roll error at ``depth`` of insertion, worst roll error from there on) [rad]."""
    roll = log.roll_error()[log.index_at_depth(depth):]
    return float(roll[0]), float(roll.max())


def position_accuracy(seed=1):
    """:func:`position_rms` of one steered insertion to Table I trial 3."""
    return position_rms(run_insertion(Scenario(), seed))


def roll_convergence(seed=2, depth=0.12):
    """:func:`roll_after` 20 mm; the filter's roll guess is off by 90 deg."""
    return roll_after(run_insertion(Scenario(roll_offset=np.pi / 2, depth=depth), seed))


@dataclass(frozen=True)
class MonteCarlo:
    fraction_inside: float    # of the ticks where the average NEES is inside the band
    band: np.ndarray          # two-sided 95 % chi-square band of the average NEES
    average_nees: np.ndarray  # per tick, over the common duration of the runs
    roll_at_20mm: np.ndarray  # rad, per run


def monte_carlo(runs=50, seed=3, depth=0.12):
    """
    Average NEES of ``runs`` steered insertions against the two-sided 95 % band.

    The filter's initial roll errors are drawn uniformly on the circle: the
    spread its unknown-roll prior assumes.  Targets cycle through Table I.
    """
    rng = np.random.default_rng(seed)
    logs = [run_insertion(Scenario(target=tuple(TABLE_I[i % len(TABLE_I)]), depth=depth,
                                   roll_offset=rng.uniform(-np.pi, np.pi)), seed * 1000 + i)
            for i in range(runs)]
    return MonteCarlo(*average_nees(logs), np.array([roll_after(log)[0] for log in logs]))


def average_nees(logs):
    """(fraction inside, two-sided 95 % band, average pose NEES per tick) of ``logs``."""
    runs, n = len(logs), min(len(log.time) for log in logs)
    average = np.mean([log.nees()[:n] for log in logs], axis=0)
    band = chi2.ppf([0.025, 0.975], 6 * runs) / runs
    inside = (average >= band[0]) & (average <= band[1])
    return float(inside.mean()), band, average


@dataclass(frozen=True)
class EffectsStudy:
    targets: np.ndarray            # (runs, 3) m, Table I targets of the runs
    roll_p95: float                # rad, 95th percentile of |roll error|, all ticks of all runs
    curvature_at_40mm: np.ndarray  # relative k error at 40 mm of insertion, per run
    curvature_after_40mm: np.ndarray   # worst relative k error from 40 mm on, per run
    nees: tuple                    # average_nees of the runs


def effects_study(runs=18, seed=9, depth=0.12, windup=WINDUP, slip_ratio=1.0,
                  curvature_offset=CURVATURE_OFFSET, variation=0.0, filter_windup=None,
                  filter_slip_ratio=None, windup_limit_sigma=0.0, curvature_sigma=CURVATURE_SIGMA,
                  process_noise=ProcessNoise()):
    """
    Steered insertions to Table I's targets whose truth has windup and a k off the filter's.

    The truth: ``windup`` [rad] at 100 mm with ``slip_ratio``, k = (1 +
    ``curvature_offset``) times the filter's prior, varying along the path
    by ``variation`` (RMS, seeded per run).  The filter: a windup state with
    the limit ``filter_windup`` and ``filter_slip_ratio`` (None: the truth's;
    a limit 0: no state), the limit estimated from the prior sigma
    ``windup_limit_sigma`` (0: fixed), and k
    estimated from the prior sigma ``curvature_sigma`` (0: k fixed); its roll
    is known at the start.  Curvature errors are against the truth's k at
    the tip's depth.  ``process_noise`` is the truth's walk and the filter's model.
    """
    rng = np.random.default_rng(seed)
    logs = []
    for i in range(runs):
        scenario = Scenario(
            target=tuple(TABLE_I[i % len(TABLE_I)]), depth=depth,
            roll_offset=rng.normal(scale=KNOWN_ROLL_SIGMA), roll_sigma=KNOWN_ROLL_SIGMA,
            true_curvature=(1.0 + curvature_offset) * Scenario.curvature,
            disturbances=NeedleDisturbances(windup_at_100mm=windup, windup_slip_ratio=slip_ratio,
                                            curvature_variation=variation, curvature_seed=i),
            windup_at_100mm=windup if filter_windup is None else filter_windup,
            windup_slip_ratio=slip_ratio if filter_slip_ratio is None else filter_slip_ratio,
            windup_limit_sigma=windup_limit_sigma,
            curvature_sigma=curvature_sigma, process_noise=process_noise)
        logs.append(run_insertion(scenario, seed * 1000 + i))
    roll = np.concatenate([log.roll_error() for log in logs])
    at = [log.index_at_depth(0.04) for log in logs]
    return EffectsStudy(TABLE_I[np.arange(runs) % len(TABLE_I)], float(np.percentile(roll, 95)),
                        np.array([log.curvature_error()[i] for log, i in zip(logs, at)]),
                        np.array([np.abs(log.curvature_error()[i:]).max()
                                  for log, i in zip(logs, at)]),
                        average_nees(logs))


def outlier_rejection(seed=4, time=3.0, depth=0.03):
    """(outcome of the outlier, rejected count, worst position error after it [m])."""
    log = run_insertion(Scenario(outlier_time=time, depth=depth), seed)
    outcome = log.outcomes[int(np.argmax(log.sample_time >= time))]
    worst = log.position_error()[log.time >= time].max()
    return outcome, log.diagnostics.rejected, float(worst)


def dropout_recovery(seed=5, start=3.0, duration=0.5, settle=0.5, depth=0.03):
    """
    Return (settled error, worst error, sigma growth) of a tracker dropout.

    The error ``settle`` after samples resume [m], the worst error in the dropout [m], the growth
    factor of the position sigma over the dropout.
    """
    log = run_insertion(Scenario(dropout=(start, start + duration), depth=depth), seed)
    error = log.position_error()
    sigma = np.sqrt(np.trace(log.covariance[:, :3, :3], axis1=1, axis2=2))
    before, resume, after = np.searchsorted(log.time, [start, start + duration,
                                                       start + duration + settle])
    return (float(error[after]), float(error[before:resume].max()),
            float(sigma[resume - 1] / sigma[before]))


def calibration_error(seed=6, process_noise=EXACT_MODEL, depth=0.08):
    """
    (relative k error, RMS fit residual [m]) from the samples of an insertion without rotation.

    With the default ``EXACT_MODEL`` the true path is the circle of model (1);
    with process noise it wanders off it, and k is that of the nominal circle.
    """
    scenario = Scenario(steer=False, depth=depth, process_noise=process_noise)
    fit = calibrate_curvature(run_insertion(scenario, seed).sample_position)
    return fit.curvature / scenario.curvature - 1.0, fit.rms_residual


def orientation_cases(seed=7, depth=0.025):
    """{name: (roll error at 20 mm [rad], estimate / measurement RMS)}, roll guess off 90 deg."""
    out = {}
    for name, rotation in ORIENTATIONS.items():
        scenario = Scenario(initial_rotation=rotation, roll_offset=np.pi / 2, depth=depth,
                            initial_position=np.array([0.05, -0.1, 0.2]))
        log = run_insertion(scenario, seed)
        estimate, measurement = position_rms(log)
        out[name] = (roll_after(log)[0], estimate / measurement)
    return out


EFFECT_CASES = {
    'windup 45 deg at 100 mm, true k 20 % over the prior; both states': {},
    'the same truth, neither state (the filter with its defaults)':
        {'filter_windup': 0.0, 'curvature_sigma': 0.0},
    'the same, with stick-slip (slip ratio 0.5)': {'slip_ratio': 0.5},
    'the same, stick-slip, the filter without it (slip ratio 1)':
        {'slip_ratio': 0.5, 'filter_slip_ratio': 1.0},
    'the same, the limit estimated from 45 +- 20 deg': {'windup_limit_sigma': LIMIT_SIGMA},
    'the same, the limit configured 30 deg': {'filter_windup': np.radians(30.0)},
    'the same, the limit estimated from 30 +- 20 deg':
        {'filter_windup': np.radians(30.0), 'windup_limit_sigma': LIMIT_SIGMA},
    'no windup in the truth, the limit configured 45 deg':
        {'windup': 0.0, 'filter_windup': WINDUP},
    'no windup in the truth, the limit estimated from 45 +- 20 deg':
        {'windup': 0.0, 'filter_windup': WINDUP, 'windup_limit_sigma': LIMIT_SIGMA},
    'the same, k varying along the path (RMS 10 %, 30 mm)': {'variation': 0.1},
    'no effects in the truth; curvature state on': {'windup': 0.0, 'curvature_offset': 0.0},
    'no effects in the truth; neither state':
        {'windup': 0.0, 'curvature_offset': 0.0, 'curvature_sigma': 0.0},
}


def print_effects(name, study):
    """Print the figures of one :func:`effects_study`."""
    off_axis = np.any(study.targets[:, :2] != 0, axis=1)
    fraction, band, average = study.nees
    at, after = 100 * np.abs(study.curvature_at_40mm), 100 * study.curvature_after_40mm
    print(f'{name}: roll error p95 {np.degrees(study.roll_p95):.2f} deg (need <= 10); '
          f'|k error| at 40 mm worst {at[off_axis].max():.2f} % off-axis targets, '
          f'{at[~off_axis].max():.2f} % on-axis; worst from 40 mm on {after[off_axis].max():.2f} '
          f'% / {after[~off_axis].max():.2f} % (need <= 3); average NEES {average.mean():.2f}, '
          f'inside [{band[0]:.2f}, {band[1]:.2f}] {100 * fraction:.0f} % of {len(average)} ticks')


def main():
    estimate, measurement = position_accuracy()
    print(f'position RMS: estimate {1e3 * estimate:.3f} mm, samples {1e3 * measurement:.3f} mm, '
          f'ratio {estimate / measurement:.2f} (need < 0.6)')
    at, worst = roll_convergence()
    print(f'roll, guess off by 90 deg: error {np.degrees(at):.2f} deg at 20 mm, '
          f'worst after {np.degrees(worst):.2f} deg (need < 5)')
    mc = monte_carlo()
    nees = mc.average_nees
    print(f'NEES, 50 runs, roll guess off uniformly on the circle: average {nees.mean():.2f}, '
          f'inside [{mc.band[0]:.2f}, {mc.band[1]:.2f}] {100 * mc.fraction_inside:.0f} % of '
          f'{len(nees)} ticks (aim > 80 %), worst {nees.max():.1f} '
          f'at {nees.argmax() / Scenario().predict_rate:.2f} s')
    roll = np.degrees(mc.roll_at_20mm)
    print(f'  roll error at 20 mm in those runs: median {np.median(roll):.2f} deg, '
          f'worst {roll.max():.2f} deg, {np.sum(roll >= 5)} of {len(roll)} at or above 5 deg')
    outcome, rejected, worst = outlier_rejection()
    print(f'10 mm outlier: {outcome.value}, {rejected} rejected in the run, '
          f'worst error after it {1e3 * worst:.3f} mm')
    settled, worst, growth = dropout_recovery()
    print(f'0.5 s dropout: worst error in it {1e3 * worst:.3f} mm, position sigma x{growth:.2f}, '
          f'error 0.5 s after resume {1e3 * settled:.3f} mm (need < 0.3)')
    error, residual = calibration_error()
    print(f'curvature calibration, 80 mm: k error {100 * error:+.2f} % (need within 2 %), '
          f'RMS residual {1e3 * residual:.3f} mm')
    errors = [calibration_error(seed, ProcessNoise())[0] for seed in range(100, 110)]
    print(f'  with the default process noise in the truth, 10 seeds: '
          f'RMS {100 * _rms(errors):.2f} %, worst {100 * np.max(np.abs(errors)):.2f} %')
    for name, (roll, ratio) in orientation_cases().items():
        print(f'initial pose {name}: roll error at 20 mm {np.degrees(roll):.2f} deg, '
              f'RMS ratio {ratio:.2f}')
    for name, kwargs in EFFECT_CASES.items():
        print_effects(name, effects_study(**kwargs))


if __name__ == '__main__':
    main()
