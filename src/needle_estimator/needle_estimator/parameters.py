"""Parameters of the estimator node (config/needle_estimator.yaml), SI units."""
import math

from needle_common.param_spec import Param

from .noise import ProcessNoise, TrackerNoise
from .tip_filter import UNKNOWN_ROLL_SIGMA

_P, _T = ProcessNoise(), TrackerNoise()

SPEC = [
    Param('curvature', 1 / 0.128,
          'path curvature k of model (1) used for prediction (from the calibration), '
          'or the prior of its estimate', '1/m', min=0.0),
    Param('curvature_sigma', 0.0,
          'prior standard deviation of k, estimated online as a filter state '
          '(0: k fixed at curvature)', '1/m', min=0.0),
    Param('windup_at_100mm', 0.0,
          'torsional windup as a filter state: the twist between base and tip that friction '
          'holds at 100 mm of insertion (0: no windup state, the tip turns with the base)',
          'rad', min=0.0, max=2 * math.pi),
    Param('windup_limit_sigma', 0.0,
          'windup state: prior standard deviation of windup_at_100mm, estimated online '
          '(0: the limit fixed)', 'rad', min=0.0),
    Param('windup_slip_ratio', 1.0,
          'windup state: the twist after a slip as a fraction of the limit (1: no stick-slip)',
          min=0.0, max=1.0, min_exclusive=True),
    Param('position_noise', _T.position_sigma,
          'tracker position noise, standard deviation per axis', 'm',
          min=0.0, min_exclusive=True),
    Param('tangent_noise', _T.tangent_sigma,
          'tracker tangent noise, standard deviation per tilt axis', 'rad',
          min=0.0, min_exclusive=True),
    Param('insertion_slip', _P.insertion_slip,
          'process noise: position walk along the tip z per insertion',
          'm/sqrt(m)', min=0.0),
    Param('insertion_angle', _P.insertion_angle, 'process noise: orientation walk per insertion',
          'rad/sqrt(m)',
          min=0.0),
    Param('rotation_angle', _P.rotation_angle, 'process noise: roll walk per axial rotation',
          'rad/sqrt(rad)',
          min=0.0),
    Param('time_position', _P.time_position, 'process noise: position walk per second',
          'm/sqrt(s)', min=0.0),
    Param('time_angle', _P.time_angle, 'process noise: orientation walk per second', 'rad/sqrt(s)',
          min=0.0),
    Param('windup_angle', _P.windup_angle,
          'process noise: walk of the windup state per base rotation', 'rad/sqrt(rad)', min=0.0),
    Param('curvature_walk', _P.curvature_walk,
          'process noise: walk of the curvature state per insertion', '1/m/sqrt(m)', min=0.0),
    Param('gate_probability', 0.999,
          'innovation gate: chi-square probability (5 DOF) of a sample accepted',
          min=0.5, max=1.0, min_exclusive=True),
    Param('feedback_timeout', 0.1, 'joint states older than this are stale; the commands are used',
          's',
          min=0.0, min_exclusive=True),
    Param('initial_roll', 0.0, 'initial roll guess about the needle axis (needle_base roll = 0)',
          'rad',
          min=-math.pi, max=math.pi),
    Param('initial_roll_sigma', 0.05,
          f'initial roll standard deviation ({UNKNOWN_ROLL_SIGMA:.3f} = unknown)',
          'rad', min=0.0, max=UNKNOWN_ROLL_SIGMA, min_exclusive=True),
    Param('max_prediction_time', 0.1,
          'state invalid when no sample fused for longer (tracker silent); '
          'commands are extrapolated no further past the latest joint state', 's',
          min=0.0, min_exclusive=True),
    Param('max_joint_age', 0.1,
          'state invalid when the latest joint state is older (driver silent): past it the '
          'joints are not known', 's',
          min=0.0, min_exclusive=True),
    Param('future_tolerance', 0.05, 'samples stamped further ahead of the node clock are dropped',
          's',
          min=0.0),
    Param('max_sample_age', 1.0, 'samples older than this at the node clock are dropped', 's',
          min=0.0, min_exclusive=True),
    Param('max_consecutive_rejections', 20,
          'reacquire (state invalid) after this many rejections in a row',
          min=1),
    Param('reinit_samples', 8,
          'reacquisition: agreeing samples that re-initialise the filter', min=2),
    Param('reinit_span', 0.15, 'reacquisition: least time the agreeing samples span', 's',
          min=0.0),
    Param('target_acceleration_noise', 1e-4,
          'target coil filter: white acceleration density of the target',
          'm/s^1.5', min=0.0, min_exclusive=True),
    Param('target_timeout', 1.0,
          'target coil filter: restart after a gap in the coil samples longer than this',
          's', min=0.0, min_exclusive=True),
    Param('rate', 100.0, 'tip state publishing rate (predicting between samples)', 'Hz', min=1.0,
          max=1000.0),
]
