"""
Seeded closed-loop simulation of model (1) for the estimator study (no ROS).

The truth is model (1) driven by the drives' joint motion plus the filter's
own process-noise model (noise.py, error_state.py), at ``true_curvature``;
with ``disturbances`` the motion model (1) gives is that of the simulated
rig's true needle (needle_model.needle_truth: torsional windup, curvature along
the path) instead, the process noise on top; the tracker adds its
noise model; a minimal steering law, the boundary-layer law (19) on
sigma (4) with the paper's gains, steers on the filter's ESTIMATE, so the loop
closes through the filter.  The drives are ideal: joint rates equal the latest
command, reported with the joint states at every filter tick.
"""
from dataclasses import dataclass, field

from needle_model.needle_truth import TrueNeedle
from needle_model.so3 import exp_so3, rot_z
from needle_model.unicycle import propagate, tip_error
import numpy as np

from .error_state import pose_error
from .measurement import TrackerSample
from .noise import ProcessNoise, TrackerNoise
from .tip_filter import TipFilter, UNKNOWN_ROLL_SIGMA


@dataclass(frozen=True)
class SteeringGains:
    """Section IX-B: lambda1 = 5 mm/s, lambda2 = 2 pi rad/s, epsilon = 10 deg."""

    insertion_speed: float = 5e-3        # lambda1, m/s
    rotation_speed: float = 2 * np.pi    # lambda2, rad/s
    boundary_layer: float = np.radians(10.0)  # epsilon, rad


def boundary_layer_inputs(e, gains):
    """(u1, u2) of law (19) for the tip-frame target error ``e`` (2)."""
    sigma = np.arctan2(e[0], -e[1])
    if abs(sigma) > gains.boundary_layer:
        u2 = gains.rotation_speed * np.sign(sigma)
    else:
        u2 = gains.rotation_speed * sigma / gains.boundary_layer
    return np.array([gains.insertion_speed, u2])


@dataclass(frozen=True)
class Scenario:
    target: tuple = (0.02, -0.02, 0.085)   # m, initial tip frame (Table I, trial 3)
    steer: bool = True                     # False: insert at lambda1 without rotation
    depth: float = 0.12                    # m of insertion at which to stop at the latest
    curvature: float = 1 / 0.128           # 1/m, the filter's (its prior when estimated)
    true_curvature: float = None           # 1/m, the truth's (None: ``curvature``)
    disturbances: object = None            # needle_truth NeedleDisturbances of the truth, or None
    windup_at_100mm: float = 0.0           # rad, the filter's windup state (0: none)
    windup_slip_ratio: float = 1.0         # the filter's stick-slip (1: none)
    windup_limit_sigma: float = 0.0        # rad, the filter's prior on the limit (0: fixed)
    curvature_sigma: float = 0.0           # 1/m, the filter's prior on k (0: k not estimated)
    initial_rotation: np.ndarray = field(default_factory=lambda: np.eye(3))   # truth, needle_base
    initial_position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    roll_offset: float = 0.0               # rad, the filter's roll guess minus the true roll
    roll_sigma: float = UNKNOWN_ROLL_SIGMA  # rad, the filter's initial roll uncertainty
    tracker_rate: float = 40.0             # Hz
    predict_rate: float = 100.0            # Hz, filter ticks (and controller, joint states)
    joint_feedback: bool = True            # False: the filter sees the commands only
    process_noise: ProcessNoise = ProcessNoise()
    tracker_noise: TrackerNoise = TrackerNoise()
    outlier_time: float = None             # s: the first sample from then is off by outlier_offset
    outlier_offset: float = 0.01           # m, in a random direction
    dropout: tuple = None                  # (start, end) s: no samples delivered in between
    gains: SteeringGains = SteeringGains()

    @property
    def k_true(self):
        """Return the truth's k [1/m]."""
        return self.curvature if self.true_curvature is None else self.true_curvature


@dataclass
class InsertionLog:
    """Truth and estimate at every filter tick, and every tracker sample."""

    time: np.ndarray             # (N,) s
    depth: np.ndarray            # (N,) m, insertion joint
    true_rotation: np.ndarray    # (N, 3, 3)
    true_position: np.ndarray    # (N, 3)
    rotation: np.ndarray         # (N, 3, 3) estimate
    position: np.ndarray         # (N, 3)
    covariance: np.ndarray       # (N, n, n), n the filter's state dimension
    windup: np.ndarray           # (N,) rad, estimated twist (0 without the state)
    true_windup: np.ndarray      # (N,) rad, true twist, base angle minus tip angle
    curvature: np.ndarray        # (N,) 1/m, the filter's k
    true_curvature: np.ndarray   # (N,) 1/m, the truth's k at its depth
    sample_time: np.ndarray      # (M,) s, delivered samples
    sample_position: np.ndarray  # (M, 3) m, measured
    sample_truth: np.ndarray     # (M, 3) m, true tip position at the sample
    outcomes: list               # (M,) SampleOutcome
    diagnostics: object          # FilterDiagnostics at the end

    def sample_error(self):
        """(M,) m, 3-D distance of each delivered sample from the truth."""
        return np.linalg.norm(self.sample_position - self.sample_truth, axis=1)

    def pose_error(self):
        """(N, 6) error state from estimate to truth."""
        return pose_error(self.rotation, self.position, self.true_rotation, self.true_position)

    def nees(self):
        """(N,) normalised estimation error squared of the pose (6 DOF)."""
        x, p = self.pose_error(), self.covariance[:, :6, :6]
        return np.einsum('ni,ni->n', x, np.linalg.solve(p, x[..., None])[..., 0])

    def curvature_error(self):
        """(N,) relative error of the filter's k from the truth's."""
        return self.curvature / self.true_curvature - 1.0

    def position_error(self):
        """(N,) m, 3-D distance of the estimate from the truth."""
        return np.linalg.norm(self.position - self.true_position, axis=1)

    def roll_error(self):
        """(N,) rad, |dphi_z|: roll error about the needle axis."""
        return np.abs(self.pose_error()[:, 5])

    def index_at_depth(self, depth):
        return int(np.argmax(self.depth >= depth))


def measure(r, p, noise, stamp, rng):
    """Return a 5-DOF sample of the tip ``(r, p)`` with per-axis Gaussian noise."""
    position = p + rng.normal(scale=noise.position_sigma, size=3)
    tilt = np.append(rng.normal(scale=noise.tangent_sigma, size=2), 0.0)
    return TrackerSample(stamp, position, r @ exp_so3(tilt)[:, 2])


def _move_truth(r, p, u, dt, sc, rng, needle):
    """Truth over ``dt``: model (1), or the motion of ``needle`` (TrueNeedle), then the noise."""
    if needle is None:
        r, p = propagate(r, p, u[0], u[1], sc.k_true, dt)
    elif dt > 0:
        r0, p0 = needle.rotation, needle.position
        needle.advance(dt, *u)
        r, p = r @ r0.T @ needle.rotation, p + r @ r0.T @ (needle.position - p0)
    n = rng.normal(size=6) * np.sqrt(sc.process_noise.variances(u[0] * dt, u[1] * dt, dt))
    return r @ exp_so3(n[3:]), p + r @ n[:3]


def run_insertion(sc, seed):
    """One closed-loop insertion; stops when the estimated e_z <= 0 or at ``sc.depth``."""
    rng = np.random.default_rng(seed)
    r, p = np.array(sc.initial_rotation, dtype=float), np.array(sc.initial_position, dtype=float)
    target = r @ np.asarray(sc.target) + p
    flt = TipFilter(sc.curvature, sc.process_noise, sc.tracker_noise,
                    initial_rotation=r @ rot_z(sc.roll_offset), initial_roll_sigma=sc.roll_sigma,
                    windup_at_100mm=sc.windup_at_100mm, windup_slip_ratio=sc.windup_slip_ratio,
                    windup_limit_sigma=sc.windup_limit_sigma, curvature_sigma=sc.curvature_sigma)
    needle = None
    if sc.disturbances is not None:
        needle = TrueNeedle(sc.k_true, sc.disturbances)
    joints, u = np.zeros(2), np.zeros(2)
    ticks = samples = 0
    t = 0.0
    rows, sample_rows = [], []
    outlier_pending = sc.outlier_time is not None
    while True:
        t_tick, t_sample = ticks / sc.predict_rate, samples / sc.tracker_rate
        t_next = min(t_tick, t_sample)
        r, p = _move_truth(r, p, u, t_next - t, sc, rng, needle)
        joints += u * (t_next - t)
        t = t_next
        if t_sample == t:
            samples += 1
            sample = measure(r, p, sc.tracker_noise, t, rng)
            if outlier_pending and t >= sc.outlier_time:
                outlier_pending = False
                direction = rng.normal(size=3)
                sample = TrackerSample(t, sample.position + sc.outlier_offset * direction
                                       / np.linalg.norm(direction), sample.tangent)
            if sc.dropout is None or not sc.dropout[0] <= t < sc.dropout[1]:
                sample_rows.append((t, sample.position, p, flt.update(sample)))
        if t_tick == t:
            ticks += 1
            flt.predict(t)
            twist, k = ((0.0, sc.k_true) if needle is None
                        else (needle.base_angle - needle.tip_angle, needle.curvature()))
            rows.append((t, joints[0], r, p, flt.rotation, flt.position, flt.covariance(),
                         flt.windup, twist, flt.curvature, k))
            e = tip_error(flt.rotation, flt.position, target)
            if joints[0] >= sc.depth or (sc.steer and e[2] <= 0.0):
                break
            if sc.steer:
                u = boundary_layer_inputs(e, sc.gains)
            else:
                u = np.array([sc.gains.insertion_speed, 0.0])
            flt.motion.set_command(*u)
            if sc.joint_feedback:
                flt.motion.add_joint_state(t, joints[0], joints[1], u[0], u[1])
    columns = [np.array(c) for c in zip(*rows)]
    *sample_columns, outcomes = zip(*sample_rows)
    return InsertionLog(*columns, *(np.array(c) for c in sample_columns), list(outcomes),
                        flt.diagnostics)
