"""TipFilter bookkeeping: initialisation, time handling, gating, counters, covariance."""
import copy

from needle_estimator.measurement import TrackerSample
from needle_estimator.noise import ProcessNoise, TrackerNoise
from needle_estimator.tip_filter import align_tangent, SampleOutcome, TipFilter, UNKNOWN_ROLL_SIGMA
from needle_model.so3 import exp_so3, log_so3, rot_z
from needle_model.unicycle import propagate
import numpy as np
import pytest

K = 1 / 0.128
NOISE = TrackerNoise()
QUIET = ProcessNoise(0.0, 0.0, 0.0, 0.0, 0.0)
Z = np.array([0.0, 0.0, 1.0])


def started(rotation=np.eye(3), position=np.zeros(3), **kwargs):
    flt = TipFilter(K, **kwargs)
    assert flt.update(TrackerSample(0.0, position, rotation[:, 2])) is SampleOutcome.INITIALISED
    return flt


def test_initialises_from_the_first_usable_sample():
    flt = TipFilter(K)
    assert not flt.initialised and np.all(np.isnan(flt.covariance()))
    nan_sample = TrackerSample(0.0, np.zeros(3), np.array([np.nan, 0, 1]))
    assert flt.update(nan_sample) is SampleOutcome.SKIPPED
    tangent = np.array([1.0, 0.0, 1.0]) / np.sqrt(2)
    assert flt.update(TrackerSample(0.1, np.ones(3), tangent)) is SampleOutcome.INITIALISED
    assert flt.time == 0.1 and np.allclose(flt.position, 1.0)
    assert np.allclose(flt.rotation[:, 2], tangent)
    sigma = np.sqrt(np.diag(flt.covariance()))
    expected = [NOISE.position_sigma] * 3 + [NOISE.tangent_sigma] * 2 + [UNKNOWN_ROLL_SIGMA]
    assert np.allclose(sigma, expected)
    assert flt.diagnostics.skipped == 1 and flt.time_since_fused == 0.0


def test_known_initial_roll_is_kept():
    flt = started(initial_rotation=rot_z(0.3), initial_roll_sigma=0.01)
    assert np.allclose(flt.rotation, rot_z(0.3)) and np.isclose(flt.covariance()[5, 5], 1e-4)


@pytest.mark.parametrize('tangent', [[0, 0, -1.0], [-1.0, 0, 0], [0, 1.0, 0], [0.3, -0.4, -0.866]])
def test_align_tangent_only_tilts_the_guess(tangent):
    guess = rot_z(0.7)
    tangent = np.array(tangent) / np.linalg.norm(tangent)
    r = align_tangent(guess, tangent)
    assert np.allclose(r.T @ r, np.eye(3)) and np.isclose(np.linalg.det(r), 1.0)
    assert np.allclose(r[:, 2], tangent)
    assert abs(log_so3(guess.T @ r)[2]) < 1e-12            # no roll about the guess's axis


def test_prediction_is_exact_and_splits_freely():
    """Many small predicts == one closed-form step; with Q = 0 the covariances agree too."""
    r0 = exp_so3(np.array([0.3, -2.0, 1.0]))
    a, b = (started(r0, initial_rotation=r0, process_noise=QUIET) for _ in range(2))
    for flt in (a, b):
        flt.motion.set_command(0.005, 3.0)                # no joint feedback: the command
    for t in np.linspace(0.01, 2.0, 200):
        a.predict(t)
    b.predict(2.0)
    r, p = propagate(r0, np.zeros(3), 0.005, 3.0, K, 2.0)
    for flt in (a, b):
        assert np.allclose(flt.rotation, r, atol=1e-12)
        assert np.allclose(flt.position, p, atol=1e-12)
    assert np.allclose(a.covariance(), b.covariance(), rtol=1e-9, atol=1e-18)
    assert np.allclose(a.motion.travelled, [0.01, 6.0])


def test_predicted_is_a_prediction_that_leaves_the_filter_alone():
    flt = started(process_noise=ProcessNoise())
    flt.motion.set_command(0.005, 3.0)
    flt.predict(0.2)
    before = (flt.time, flt.rotation.copy(), flt.position.copy(), flt.covariance(),
              flt.motion.travelled.copy())
    ahead = flt.predicted(0.35)
    assert (flt.time, flt.motion.travelled.tolist()) == (before[0], before[4].tolist())
    assert np.array_equal(flt.rotation, before[1]) and np.array_equal(flt.position, before[2])
    assert np.array_equal(flt.covariance(), before[3])
    # the same as predicting the filter itself
    flt.predict(0.35)
    assert ahead.time == flt.time and np.allclose(ahead.motion.travelled, flt.motion.travelled)
    assert np.array_equal(ahead.rotation, flt.rotation) and np.array_equal(ahead.position,
                                                                           flt.position)
    assert np.array_equal(ahead.covariance(), flt.covariance())


def test_gap_grows_the_covariance_and_stale_samples_are_dropped():
    flt = started()
    flt.motion.set_command(0.005, 0.0)
    sigma = []
    for t in np.arange(1, 51) * 0.01:
        flt.predict(t)
        sigma.append(np.trace(flt.covariance()[:3, :3]))
    assert np.all(np.diff(sigma) > 0) and np.isclose(flt.time_since_fused, 0.5)
    stale = TrackerSample(0.3, flt.position, flt.rotation[:, 2])
    assert flt.update(stale) is SampleOutcome.DROPPED
    assert flt.diagnostics.dropped == 1 and flt.time == 0.5
    assert not flt.predict(0.4) and flt.time == 0.5


def test_outlier_rejected_then_good_sample_fused():
    flt = started()
    flt.motion.set_command(0.005, 0.0)
    flt.predict(0.5)
    position, covariance = flt.position.copy(), flt.covariance()
    outlier = TrackerSample(0.5, position + [0.01, 0, 0], flt.rotation[:, 2])
    assert flt.update(outlier) is SampleOutcome.REJECTED
    d = flt.diagnostics
    assert d.rejected == 1 and d.consecutive_rejections == 1 and d.nis > flt.gate
    assert np.allclose(d.innovation, [0.01, 0, 0, 0, 0])
    assert np.array_equal(flt.position, position)
    assert np.array_equal(flt.covariance(), covariance)
    good = TrackerSample(0.5, position + [2e-4, 0, 0], flt.rotation[:, 2])
    assert flt.update(good) is SampleOutcome.FUSED
    assert d.consecutive_rejections == 0 and d.fused == 1 and d.last_fused_stamp == 0.5
    assert 0 < flt.position[0] - position[0] < 2e-4          # pulled towards the sample
    assert flt.covariance()[0, 0] < covariance[0, 0]


def test_invisible_and_nan_samples_are_skipped_without_touching_the_state():
    flt = started()
    time, position = flt.time, flt.position.copy()
    invisible = TrackerSample(1.0, np.zeros(3), Z, visible=False)
    assert flt.update(invisible) is SampleOutcome.SKIPPED
    assert flt.update(TrackerSample(1.0, np.full(3, np.nan), Z)) is SampleOutcome.SKIPPED
    assert flt.diagnostics.skipped == 2
    assert flt.time == time and np.array_equal(flt.position, position)


def test_reset_forgets():
    flt = started()
    flt.reset()
    assert not flt.initialised and flt.diagnostics.fused == 0 and not flt.predict(1.0)


def test_covariance_is_equivariant_under_a_change_of_needle_base():
    """The position block lives in needle_base, the rotation block in the tip frame."""
    g = exp_so3(np.array([1.0, 2.0, -0.5]))
    a, b = started(np.eye(3)), started(g, initial_rotation=g)
    for flt in (a, b):
        flt.motion.set_command(0.005, 1.0)
        flt.predict(1.0)
    pa, pb = a.covariance(), b.covariance()
    assert np.allclose(g @ pa[:3, :3] @ g.T, pb[:3, :3], rtol=1e-9, atol=1e-20)
    assert np.allclose(pa[3:, 3:], pb[3:, 3:], rtol=1e-9, atol=1e-20)


@pytest.mark.parametrize('drive_rate', [0.0, 2.0])
@pytest.mark.parametrize('delay', [0.25, 0.9, 1.5])
def test_late_joint_feedback_replaces_the_commanded_motion(delay, drive_rate):
    """
    Late joint feedback replaces the commanded motion.

    From t = 1 s the commands ask u2 = -3.7 rad/s while the drives stand still but for 0.2 s
    at ``drive_rate`` late in the delay (0: the liver trajectory's 0.24 s case); their joint
    states arrive ``delay`` s late. Once they come the samples are fused again with the measured
    motion, so no roll error is left; past the joint history (1 s) they are not fused again, but
    the first step on fresh feedback hands out what the joints did, so the motion is the
    measured one all the same.
    """
    flt = started(process_noise=QUIET)
    late = []
    turn_from, turn_to = max(1.0 + delay - 0.3, 1.0), max(1.0 + delay - 0.1, 1.2)

    def joint(stamp):
        rate = drive_rate if turn_from <= stamp < turn_to else 0.0
        return drive_rate * min(max(stamp - turn_from, 0.0), turn_to - turn_from), rate

    for tick in range(1, int((1.0 + delay + 0.5) / 0.005)):
        t = tick * 0.005
        if t >= 1.0:
            flt.motion.set_command(0.0, -3.7)
        if 1.0 <= t < 1.0 + delay:
            late.append(t)
        else:
            for stamp in late + [t]:
                rotation, rate = joint(stamp)
                flt.motion.add_joint_state(stamp, 0.0, rotation, 0.0, rate)
            late.clear()
        if tick % 5 == 0:
            assert flt.update(TrackerSample(t, np.zeros(3), Z)) is SampleOutcome.FUSED
        if tick == 221:                           # while on commands: counted, and still after
            assert flt.update(TrackerSample(t, np.zeros(3), Z, False)) is SampleOutcome.SKIPPED
    assert flt.motion.travelled[0] == pytest.approx(0.0, abs=1e-12)
    d = flt.diagnostics
    assert d.replays == 1 and d.fused == int(flt.time / 0.025) and d.skipped == 1
    assert flt.motion.travelled[1] == pytest.approx(joint(flt.time)[0], abs=1e-9)
    # the roll followed
    assert np.allclose(rot_z(flt.motion.travelled[1]), flt.rotation, atol=1e-9)


def test_a_rejected_sample_leaves_the_time_where_it_was():
    """
    A bogus sample far ahead must not move the filter's time.

    Else the filter would drop every good sample after it as older than the state.
    """
    flt = started()
    assert flt.update(TrackerSample(1e6, np.array([5.0, 0, 0]), Z)) is SampleOutcome.REJECTED
    assert flt.time == 0.0
    assert flt.update(TrackerSample(0.025, np.zeros(3), Z)) is SampleOutcome.FUSED


@pytest.mark.parametrize('stamp, outcome',
                         [(10.2, SampleOutcome.FUTURE), (8.5, SampleOutcome.EXPIRED)])
def test_stamps_are_judged_against_the_clock(stamp, outcome):
    flt = TipFilter(K, future_tolerance=0.05, max_sample_age=1.0)
    assert flt.update(TrackerSample(stamp, np.zeros(3), Z), now=10.0) is outcome
    assert not flt.initialised
    assert (flt.diagnostics.future, flt.diagnostics.expired) == (
        (1, 0) if outcome is SampleOutcome.FUTURE else (0, 1))
    assert flt.update(TrackerSample(10.04, np.zeros(3), Z), now=10.0) is SampleOutcome.INITIALISED


def reacquiring_filter(joints=True):
    flt = started(max_consecutive_rejections=3, reinit_samples=4, reinit_span=0.07)
    if joints:
        flt.motion.add_joint_state(0.0, 0.0, 0.0, 0.0, 0.0)      # standing still
    for t in (0.025, 0.05, 0.075):
        assert flt.update(TrackerSample(t, np.array([10.0, 0, 0]), Z)) is SampleOutcome.REJECTED
    assert flt.reacquiring
    return flt


def test_a_burst_of_agreeing_bogus_samples_too_short_does_not_reinitialise():
    flt = reacquiring_filter()
    for t in np.arange(0.076, 0.080, 0.001):                  # 4 more within 4 ms
        assert flt.update(TrackerSample(t, np.array([10.0, 0, 0]), Z)) is SampleOutcome.REJECTED
    assert flt.reacquiring and flt.diagnostics.reinitialisations == 0


def test_a_sample_that_gates_again_ends_the_reacquisition():
    flt = reacquiring_filter()
    assert flt.update(TrackerSample(0.1, np.zeros(3), Z)) is SampleOutcome.FUSED
    assert not flt.reacquiring and flt.diagnostics.reinitialisations == 0


def test_disagreeing_samples_never_reinitialise():
    flt = reacquiring_filter()
    rng = np.random.default_rng(3)
    for t in np.arange(1, 41) * 0.025 + 0.075:
        assert flt.update(TrackerSample(t, 10.0 + rng.normal(scale=0.01, size=3), Z)) \
            is SampleOutcome.REJECTED
    assert flt.reacquiring and flt.diagnostics.reinitialisations == 0


def test_agreeing_samples_over_the_span_reinitialise_with_the_cause():
    flt = reacquiring_filter()
    outcomes = [flt.update(TrackerSample(t, np.array([0.02, 0, 0]), Z))
                for t in (0.1, 0.125, 0.15, 0.175)]
    assert outcomes[-1] is SampleOutcome.REINITIALISED
    assert SampleOutcome.REINITIALISED not in outcomes[:-1]
    assert not flt.reacquiring and np.allclose(flt.position, [0.02, 0, 0])
    assert (flt.diagnostics.reinitialisations == 1
            and 'rejected in a row' in flt.last_reinitialisation)


def test_without_joint_feedback_nothing_reinitialises():
    """Agreement with the motion needs the joints: without them no set is consistent."""
    flt = reacquiring_filter(joints=False)
    outcomes = [flt.update(TrackerSample(t, np.array([0.02, 0, 0]), Z))
                for t in (0.1, 0.125, 0.15, 0.175, 0.2)]
    assert SampleOutcome.REINITIALISED not in outcomes and flt.reacquiring


def test_the_optional_states_are_off_by_default_and_start_from_their_priors():
    assert started().covariance().shape == (6, 6) and started().layout.dim == 6
    flt = started(windup_at_100mm=np.radians(45.0), curvature_sigma=2.0)
    assert flt.covariance().shape == (8, 8) and (flt.windup, flt.curvature) == (0.0, K)
    assert np.array_equal(np.diag(flt.covariance())[6:], [0.0, 4.0])   # the shaft not wound


def test_the_windup_holds_the_tip_until_the_twist_reaches_the_limit():
    """100 mm in, then the base turns: the tip turns only by the turn past 45 deg."""
    flt = started(windup_at_100mm=np.radians(45.0), process_noise=QUIET)
    flt.motion.set_command(0.005, 0.0)
    flt.predict(20.0)                                    # 100 mm, no turn
    inserted = flt.rotation.copy()
    flt.motion.set_command(0.0, 1.0)
    flt.predict(20.5)                                    # 0.5 rad: held
    assert np.isclose(flt.windup, 0.5) and np.allclose(flt.rotation, inserted, atol=1e-12)
    flt.predict(21.0)                                    # 1 rad: the tip follows at the limit
    assert np.isclose(flt.windup, np.radians(45.0))
    assert np.allclose(flt.rotation, inserted @ rot_z(1.0 - np.radians(45.0)), atol=1e-12)
    plain = started(process_noise=QUIET)                 # without the state the tip turns at once
    plain.motion.set_command(0.0, 1.0)
    plain.predict(0.5)
    assert np.allclose(plain.rotation, rot_z(0.5), atol=1e-12)


@pytest.mark.parametrize('windup', [0.0, np.radians(45.0)])
def test_curvature_20_percent_off_is_estimated_from_the_samples(windup):
    """An arc of the true k, 40 mm, sampled with noise: the estimate ends within 1 % of it."""
    rng = np.random.default_rng(9)
    flt = started(curvature_sigma=2.0, windup_at_100mm=windup)
    flt.motion.set_command(0.005, 0.0)
    r, p, k_true = np.eye(3), np.zeros(3), 1.2 * K
    for t in np.arange(1, 321) * 0.025:
        r, p = propagate(r, p, 0.005, 0.0, k_true, 0.025)
        tangent = r @ exp_so3(np.append(rng.normal(scale=NOISE.tangent_sigma, size=2), 0.0))[:, 2]
        position = p + rng.normal(scale=NOISE.position_sigma, size=3)
        flt.update(TrackerSample(t, position, tangent))
    assert flt.diagnostics.fused >= 318                  # the 0.999 gate: a false alarm or so
    sigma = np.sqrt(flt.covariance()[-1, -1])
    assert abs(flt.curvature / k_true - 1.0) < 0.01 and sigma < 0.1 * 2.0   # a tenth of the prior
    assert abs(flt.curvature - k_true) < 3 * sigma


def test_a_rejected_sample_leaves_the_optional_states_alone():
    flt = started(windup_at_100mm=np.radians(45.0), curvature_sigma=2.0)
    flt.motion.set_command(0.005, 1.0)
    flt.predict(2.0)
    before = (flt.windup, flt.curvature, flt.covariance())
    outlier = TrackerSample(2.1, flt.position + [0.01, 0, 0], flt.rotation[:, 2])
    assert flt.update(outlier) is SampleOutcome.REJECTED           # predicted to 2.1 s, and back
    assert (flt.windup, flt.curvature) == before[:2] and flt.time == 2.0
    assert np.array_equal(flt.covariance(), before[2])


def test_a_windup_limit_the_needle_does_not_have_is_unlearnt():
    """Prior 45 +- 20 deg at 100 mm; the true tip turns with the base: the limit falls to ~0."""
    rng = np.random.default_rng(10)
    flt = started(windup_at_100mm=np.radians(45.0), windup_limit_sigma=np.radians(20.0),
                  initial_roll_sigma=0.05)
    assert flt.layout.c == 7 and np.isclose(flt.covariance()[7, 7], np.radians(20.0) ** 2)
    flt.motion.set_command(0.005, 1.0)
    r, p = np.eye(3), np.zeros(3)
    for t in np.arange(1, 481) * 0.025:                    # 60 mm, turning at 1 rad/s
        r, p = propagate(r, p, 0.005, 1.0, K, 0.025)
        tangent = r @ exp_so3(np.append(rng.normal(scale=NOISE.tangent_sigma, size=2), 0.0))[:, 2]
        flt.update(TrackerSample(t, p + rng.normal(scale=NOISE.position_sigma, size=3), tangent))
    assert flt.windup_at_100mm < np.radians(10.0)
    assert abs(log_so3(flt.rotation.T @ r)[2]) < np.radians(2.0)     # the roll followed


def test_a_reinitialisation_mid_insertion_keeps_the_depth_the_twist_and_k():
    """100 mm in, wound to the 45 deg limit, k learnt, samples lost while the joints move."""
    limit = np.radians(45.0)
    flt = started(windup_at_100mm=limit, curvature_sigma=2.0, process_noise=QUIET,
                  max_consecutive_rejections=3, reinit_samples=4, reinit_span=0.07)
    t, joints = 0.0, np.zeros(2)

    def move(duration, rates, samples=None):
        """Joint states every 25 ms; with ``samples`` (cycled) a tracker sample at each."""
        nonlocal t, joints
        outcomes = []
        for i in range(int(round(duration / 0.025))):
            t, joints = t + 0.025, joints + 0.025 * np.asarray(rates)
            flt.motion.add_joint_state(t, *joints, *rates)
            if samples is None:
                flt.predict(t)
            else:
                position = np.array(samples[i % len(samples)])
                outcomes.append(flt.update(TrackerSample(t, position, flt.rotation[:, 2])))
        return outcomes
    move(20.0, (0.005, 0.0))                                # 100 mm
    move(1.0, (0.0, 1.0))                                   # 1 rad: the twist at its limit
    flt.curvature = 1.1 * K                                 # as if learnt
    assert np.isclose(flt.depth, 0.1) and np.isclose(flt.windup, limit)
    moved = flt.position + [0.005, 0.0, 0.0]                # the tracker's frame jumps 5 mm
    # 1 s of rejected samples while inserting 5 mm and turning back 0.3 rad (the state is
    # not predicted meanwhile, as in the node), then agreeing samples at rest
    bogus = [[10.0, 0, 0], [-10.0, 0, 0]]                   # never a consistent set
    assert set(move(1.0, (0.005, -0.3), bogus)) == {SampleOutcome.REJECTED}
    assert SampleOutcome.REINITIALISED not in move(0.075, (0.0, 0.0), [moved])
    t += 0.025
    flt.motion.add_joint_state(t, *joints, 0.0, 0.0)
    expected = copy.deepcopy(flt).predicted(t).covariance()[6:, 6:]
    assert flt.update(TrackerSample(t, moved, flt.rotation[:, 2])) \
        is SampleOutcome.REINITIALISED
    assert np.isclose(flt.depth, 0.105) and np.isclose(flt.windup, limit - 0.3)
    assert (flt.windup_at_100mm, flt.curvature) == (limit, 1.1 * K)
    assert np.allclose(flt.covariance()[6:, 6:], expected)
    before = flt.rotation.copy()
    move(0.5, (0.0, -1.0))                                  # unwinding further: tip held
    assert np.isclose(flt.windup, limit - 0.8)
    assert abs(log_so3(before.T @ flt.rotation)[2]) < 1e-9
