"""
Error-state Kalman filter of the needle tip pose on SE(3) (Sec. IX-A).

The nominal pose ``(R, p)`` is a rotation matrix and a position; it moves by
the exact solution (7)-(9) of model (1) (``needle_model.propagate``) driven by
the joint motion (joint_motion.py).  Its uncertainty is the covariance of a
6-D error state in the tangent space (ordering in error_state.py), so no
orientation is singular.

filterpy component: ``filterpy.kalman.KalmanFilter`` on the error state (an
error-state EKF).  Around the nominal pose the error dynamics and the residual
are linear to first order, so the linear filter's predict (``F``, ``Q``) and
Joseph-form update (``H``, ``R``) are exactly what is needed, while the
nonlinear parts -- exact propagation, the residual on the sphere of tangents,
injection of the correction into ``(R, p)`` -- stay outside it.  Its
``ExtendedKalmanFilter`` would need the same manifold handling around a
vector-space residual, and the ``UnscentedKalmanFilter`` would need sigma
points, mean and residual on SO(3) for no gain: the prediction is exact and
the steps are small.

Two optional states extend the pose (error_state.Layout), both off by
default: the torsional windup ``w`` (``windup_at_100mm`` > 0), the twist that
friction holds between the base the joints turn and the tip (windup.py), so
that the tip turns in model (1) by the base's turn less the twist's change,
its limit a state too with ``windup_limit_sigma`` > 0; and the curvature k of
model (1) (``curvature_sigma`` > 0, its prior standard deviation around
``curvature``), so that no calibration insertion is needed.
Neither is measured: the tracker sees where the tangent turns (the roll,
hence the twist) and how fast it turns per insertion (k).

Each sample is gated: a Mahalanobis distance (NIS) above the chi-square
quantile of ``gate_probability`` (5 DOF) rejects it unfused, and the filter's
time and state stay where they were.  Given the clock (``update(sample,
now)``), a sample stamped more than ``future_tolerance`` ahead of it, or older
than ``max_sample_age``, is refused before it can touch the state.  After
``max_consecutive_rejections`` in a row the filter is *reacquiring*: its state
is not to be acted on, a sample that gates again ends it, and only a
consistent set of samples (reacquisition.py) re-initialises it.

Late joint feedback: a sample whose step finds the joint feedback stale is
predicted with the commanded rates, which the drives may not have followed
(a stalled driver forwards none of them).  The filter keeps, for each such
sample of the last ``motion.history`` (1 s), its state before the sample's
step; when joint states arrive again, it goes back to the oldest of those
states the joint history covers and fuses the samples since with the
measured motion, so a delay of the feedback leaves no lasting error in the
roll, which the samples observe only slowly.  Commanded motion older than
that window stands.
"""
import collections
import copy
from dataclasses import dataclass, field, replace
from enum import Enum

from filterpy.kalman import KalmanFilter
from needle_model.so3 import exp_so3
from needle_model.unicycle import propagate
import numpy as np
from scipy.stats import chi2

from .error_state import inject, Layout, POSE, reset_jacobian, step_jacobians
from .joint_motion import JointMotion
from .measurement import JACOBIAN, residual, tilt
from .noise import ProcessNoise, TrackerNoise
from .reacquisition import Reacquisition
from .windup import wind, windup_limit

UNKNOWN_ROLL_SIGMA = np.pi / np.sqrt(3.0)   # rad: the spread of a roll uniform on the circle


class SampleOutcome(Enum):
    INITIALISED = 'initialised'   # the sample started the filter
    FUSED = 'fused'
    REJECTED = 'rejected'         # failed the innovation gate
    SKIPPED = 'skipped'           # not visible, or NaN
    DROPPED = 'dropped'           # older than the filter's state time
    FUTURE = 'future'             # stamped ahead of the clock by more than the tolerance
    EXPIRED = 'expired'           # older than the filter's window at the clock
    REINITIALISED = 'reinitialised'   # completed a consistent set while reacquiring


@dataclass
class FilterDiagnostics:
    fused: int = 0
    rejected: int = 0
    skipped: int = 0
    dropped: int = 0
    future: int = 0
    expired: int = 0
    reinitialisations: int = 0
    consecutive_rejections: int = 0
    replays: int = 0                     # times samples were fused again with late joint feedback
    # residual of the last gated sample, and its normalised innovation squared
    innovation: np.ndarray = field(default_factory=lambda: np.full(5, np.nan))
    nis: float = np.nan
    last_fused_stamp: float = np.nan     # s


@dataclass(frozen=True)
class _SavedState:
    time: float
    rotation: np.ndarray
    position: np.ndarray
    windup: float
    windup_at_100mm: float
    curvature: float
    kf: KalmanFilter
    diagnostics: FilterDiagnostics
    motion: tuple                     # JointMotion.state()


def align_tangent(r_guess, tangent):
    """Return the rotation nearest ``r_guess`` whose z axis is ``tangent`` (tilts ``r_guess``)."""
    x, y = tilt(r_guess, tangent)
    return r_guess @ exp_so3(np.array([x, y, 0.0]))


class TipFilter:
    """
    Tip pose ``(R, p)`` in needle_base from 5-DOF samples and the joint motion.

    ``curvature`` [1/m] is k of model (1), estimated from that prior with
    standard deviation ``curvature_sigma`` [1/m] (0: not estimated).
    ``windup_at_100mm`` [rad] is the twist limit of the windup state at 100 mm
    (0: no windup state, the tip turns with the base), ``windup_slip_ratio``
    the twist after a slip as a fraction of it (1: no stick-slip), estimated
    with the prior standard deviation ``windup_limit_sigma`` [rad] (0: fixed).
    ``initial_rotation`` is the guess the first sample's tangent tilts (its
    roll about the needle axis is kept, with standard deviation
    ``initial_roll_sigma`` [rad]; the default means unknown).
    ``feedback_timeout`` [s]: joint states older than this are stale
    and the commanded rates are used instead, for at most ``command_horizon``
    [s] past the latest joint state.  ``future_tolerance`` and
    ``max_sample_age`` [s] judge sample stamps against the clock;
    ``max_consecutive_rejections`` (None: never) starts reacquisition, which
    re-initialises from ``reinit_samples`` agreeing samples spanning
    ``reinit_span`` [s].
    """

    def __init__(self, curvature, process_noise=ProcessNoise(), tracker_noise=TrackerNoise(),
                 gate_probability=0.999, feedback_timeout=0.1, initial_rotation=np.eye(3),
                 initial_roll_sigma=UNKNOWN_ROLL_SIGMA, command_horizon=np.inf,
                 future_tolerance=np.inf, max_sample_age=np.inf, max_consecutive_rejections=None,
                 reinit_samples=8, reinit_span=0.15, windup_at_100mm=0.0, windup_slip_ratio=1.0,
                 windup_limit_sigma=0.0, curvature_sigma=0.0):
        self.prior_curvature = self.curvature = curvature
        self.curvature_sigma = curvature_sigma
        self.prior_windup_limit, self.windup_slip_ratio = windup_at_100mm, windup_slip_ratio
        self.windup_limit_sigma = windup_limit_sigma
        self.layout = Layout(windup=bool(windup_at_100mm > 0), curvature=bool(curvature_sigma > 0),
                             limit=bool(windup_at_100mm > 0 and windup_limit_sigma > 0))
        self.process_noise = process_noise
        self.tracker_noise = tracker_noise
        self.gate = chi2.ppf(gate_probability, JACOBIAN.shape[0])
        self.initial_rotation = np.asarray(initial_rotation, dtype=float)
        self.initial_roll_sigma = initial_roll_sigma
        self.motion = JointMotion(feedback_timeout, command_horizon=command_horizon)
        self.future_tolerance = future_tolerance
        self.max_sample_age = max_sample_age
        self.max_consecutive_rejections = max_consecutive_rejections
        self.reacquisition = Reacquisition(curvature, tracker_noise.position_sigma,
                                           tracker_noise.tangent_sigma, reinit_samples,
                                           reinit_span)
        self.last_reinitialisation = ''         # why the filter last re-initialised
        self._kf = KalmanFilter(dim_x=self.layout.dim, dim_z=5)
        self._kf.H = np.zeros((5, self.layout.dim))
        self._kf.H[:, POSE] = JACOBIAN
        self._kf.R = tracker_noise.covariance()
        self.reset()

    def reset(self):
        """Forget the state and the counters; the next usable sample initialises."""
        self.time = np.nan
        self.rotation = np.full((3, 3), np.nan)
        self.position = np.full(3, np.nan)
        self.windup, self.windup_at_100mm = 0.0, self.prior_windup_limit
        self.curvature = self.prior_curvature
        self.depth_at_start = 0.0    # m inserted when the filter (re-)initialised
        self._kf.P = np.full((self.layout.dim,) * 2, np.nan)
        self.diagnostics = FilterDiagnostics()
        self.reacquisition.clear()
        self._replay = collections.deque()   # (state before its step, sample) fused on commands

    @property
    def initialised(self):
        return bool(np.isfinite(self.time))

    @property
    def reacquiring(self):
        """Whether too many samples in a row were rejected: the state is not to be trusted."""
        limit = self.max_consecutive_rejections
        return limit is not None and self.diagnostics.consecutive_rejections >= limit

    def covariance(self):
        """Error covariance: ``[dp (needle_base), dphi (needle_tip)]``, then dw, dc, dk if on."""
        return self._kf.P.copy()

    @property
    def time_since_fused(self):
        """Seconds from the last fused (or initialising) sample to the state time."""
        return self.time - self.diagnostics.last_fused_stamp

    def initialise(self, sample):
        """
        Start at a usable ``sample``: its position and tangent, the guessed roll.

        The shaft is not wound (the depth counts from here); its limit and k are their priors.
        """
        sigma_p, sigma_t = self.tracker_noise.position_sigma, self.tracker_noise.tangent_sigma
        self.time = sample.stamp
        self.position = np.array(sample.position, dtype=float)
        self.rotation = align_tangent(self.initial_rotation, sample.tangent)
        self.windup, self.windup_at_100mm = 0.0, self.prior_windup_limit
        self.curvature = self.prior_curvature
        self._kf.x = np.zeros((self.layout.dim, 1))
        self._kf.P = np.diag([sigma_p ** 2] * 3 + [sigma_t ** 2] * 2
                             + [self.initial_roll_sigma ** 2] + [0.0] * self.layout.windup
                             + [self.windup_limit_sigma ** 2] * self.layout.limit
                             + [self.curvature_sigma ** 2] * self.layout.curvature)
        self.depth_at_start = 0.0
        self.motion.start(sample.stamp)
        self._replay = collections.deque()
        self.diagnostics.last_fused_stamp = sample.stamp

    @property
    def depth(self):
        """Return the insertion [m] since the first initialisation: the shaft friction acts on."""
        return self.depth_at_start + float(self.motion.travelled[0])

    def predict(self, stamp):
        """Integrate model (1) from the state time to ``stamp``; False if not later."""
        if not self.initialised or not stamp > self.time:
            return False
        dt = stamp - self.time
        u1, u2 = self.motion.advance(stamp)
        tip_u2, held, by_limit, slip_variance = u2, 1.0, 0.0, 0.0
        if self.layout.windup:
            depth = self.depth
            w, held, by_limit, slip_variance = wind(
                self.windup, u2 * dt, windup_limit(self.windup_at_100mm, depth),
                self.windup_slip_ratio)
            by_limit *= windup_limit(1.0, depth)           # per error of windup_at_100mm
            tip_u2 = u2 - (w - self.windup) / dt
            self.windup = w
        r, p = propagate(self.rotation, self.position, u1, tip_u2, self.curvature, dt)
        f, g = step_jacobians(self.layout, self.rotation, r, p - self.position,
                              (u1, tip_u2, self.curvature, dt), held, by_limit)
        noise, lay = self.process_noise, self.layout
        v = noise.variances(u1 * dt, u2 * dt, dt)
        if lay.dim > 6:
            v = np.concatenate([v, [noise.windup_variance(u2 * dt) + slip_variance] * lay.windup,
                                [0.0] * lay.limit,
                                [noise.curvature_variance(u1 * dt)] * lay.curvature])
        self.rotation, self.position = r, p
        q = (g * v) @ g.T      # G diag(v) G^T
        self._kf.predict(F=f, Q=q)
        self._kf.P = 0.5 * (self._kf.P + self._kf.P.T)
        self.time = stamp
        return True

    def predicted(self, stamp):
        """
        Return a copy predicted to ``stamp`` by :meth:`predict`; this filter is unchanged.

        Shallow: ``predict`` only rebinds attributes (of the filter, its
        KalmanFilter and its JointMotion), so the copy shares nothing it changes.
        """
        ahead = copy.copy(self)
        ahead._kf, ahead.motion = copy.copy(self._kf), copy.copy(self.motion)
        ahead.predict(stamp)
        return ahead

    def update(self, sample, now=None):
        """
        Predict to the sample's stamp, gate it, fuse it; returns the outcome.

        ``now`` [s]: the clock the stamps are judged against (None: not judged).
        """
        d = self.diagnostics
        if not sample.usable():
            d.skipped += 1
            return SampleOutcome.SKIPPED
        if now is not None and sample.stamp - now > self.future_tolerance:
            d.future += 1
            return SampleOutcome.FUTURE
        if now is not None and now - sample.stamp > self.max_sample_age:
            d.expired += 1
            return SampleOutcome.EXPIRED
        if not self.initialised:
            self.initialise(sample)
            return SampleOutcome.INITIALISED
        if sample.stamp < self.time:
            d.dropped += 1
            return SampleOutcome.DROPPED
        if self._replay and self.motion.fresh(sample.stamp):
            self._fuse_again_with_feedback()
        elif self.motion.stale(sample.stamp):
            while self._replay and sample.stamp - self._replay[0][0].time > self.motion.history:
                self._replay.popleft()                # older commanded motion stands
            self._replay.append((self._saved(), sample))
        outcome = self._fuse(sample)
        if outcome is SampleOutcome.FUSED:
            self.reacquisition.clear()
        elif self.reacquiring and self._consistent_set_with(sample):
            self._reinitialise(sample, f'{d.consecutive_rejections} samples rejected in a row, '
                                       f'then {self.reacquisition.count} agreeing samples')
            return SampleOutcome.REINITIALISED
        return outcome

    def _consistent_set_with(self, sample):
        """
        Whether ``sample`` completes a consistent set.

        Never without joint feedback, which the agreement with the motion needs.
        """
        joints = self.motion.joint_position(sample.stamp)
        return joints is not None and self.reacquisition.add(sample, float(joints[0]))

    def _reinitialise(self, sample, why):
        """
        Start again at ``sample``, in the same insertion.

        The state, predicted to the sample (the motion while the samples were
        rejected), gives the roll guess; the counters are kept. The needle did not
        leave the tissue: the depth goes on, and the twist, its limit and k keep
        their estimates and covariance.
        """
        d = self.diagnostics
        self.predict(sample.stamp)
        self.initial_rotation = self.rotation
        depth, states = self.depth, (self.windup, self.windup_at_100mm, self.curvature)
        kept = self._kf.P[6:, 6:].copy()
        self.initialise(sample)
        self.depth_at_start = depth
        self.windup, self.windup_at_100mm, self.curvature = states
        p = self._kf.P.copy()
        p[6:, 6:] = kept
        self._kf.P = p
        d.reinitialisations += 1
        d.consecutive_rejections = 0
        self.reacquisition.clear()
        self.last_reinitialisation = why

    def _saved(self):
        """
        Return the state, copied shallowly.

        ``predict`` and ``_fuse`` rebind what they change.
        """
        return _SavedState(self.time, self.rotation, self.position, self.windup,
                           self.windup_at_100mm, self.curvature, copy.copy(self._kf),
                           replace(self.diagnostics), self.motion.state())

    def _restore(self, saved):
        """Back to a ``saved`` state (its diagnostics are the caller's to take or leave)."""
        self.time, self.rotation, self.position = saved.time, saved.rotation, saved.position
        self.windup, self.windup_at_100mm = saved.windup, saved.windup_at_100mm
        self.curvature = saved.curvature
        self._kf = saved.kf
        self.motion.restore(saved.motion)

    def _fuse_again_with_feedback(self):
        """
        Back to the oldest saved state the joint history covers.

        Fuse the samples since again.
        """
        entries, self._replay = self._replay, collections.deque()
        while entries and not self.motion.covers(entries[0][0].time):
            entries.popleft()
        if not entries:
            return
        saved, d = entries[0][0], self.diagnostics
        self._restore(saved)
        self.diagnostics = replace(saved.diagnostics, skipped=d.skipped, dropped=d.dropped,
                                   future=d.future, expired=d.expired, replays=d.replays + 1)
        for _, sample in entries:
            self._fuse(sample)

    def _fuse(self, sample):
        d = self.diagnostics
        before = self._saved()
        self.predict(sample.stamp)
        y = residual(self.rotation, self.position, sample)
        h = self._kf.H
        s = h @ self._kf.P @ h.T + self._kf.R
        d.innovation = y
        d.nis = float(y @ np.linalg.solve(s, y))
        if d.nis > self.gate:
            self._restore(before)      # the time never moves on an ungated sample
            d.rejected += 1
            d.consecutive_rejections += 1
            return SampleOutcome.REJECTED
        self._kf.update(y[:, None])
        dx = self._kf.x[:, 0]
        self.rotation, self.position = inject(self.rotation, self.position, dx)
        reset = reset_jacobian(dx)
        if self.layout.dim > 6:
            reset_pose, reset = reset, np.eye(self.layout.dim)
            reset[POSE, POSE] = reset_pose
            self._inject_states(dx)
        self._kf.P = reset @ self._kf.P @ reset.T
        self._kf.x = np.zeros((self.layout.dim, 1))
        d.fused += 1
        d.consecutive_rejections = 0
        d.last_fused_stamp = sample.stamp
        return SampleOutcome.FUSED

    def _inject_states(self, dx):
        """Add the correction of the optional states; the twist stays within its limit."""
        lay = self.layout
        if lay.limit:
            self.windup_at_100mm = max(float(self.windup_at_100mm + dx[lay.c]), 0.0)
        if lay.windup:
            limit = windup_limit(self.windup_at_100mm, self.depth)
            self.windup = float(np.clip(self.windup + dx[lay.w], -limit, limit))
        if lay.curvature:
            self.curvature = float(self.curvature + dx[lay.k])
