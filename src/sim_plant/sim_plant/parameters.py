"""Parameters of the simulated plant node (config/sim_plant.yaml)."""
import math

from needle_common.param_spec import Param

SPEC = [
    Param('true_curvature', 1 / 0.128, 'true path curvature k of the simulated needle', '1/m', min=0.0),
    Param('tracker_rate', 40.0, 'simulated tracker sample rate', 'Hz', min=1.0, max=1000.0),
    Param('position_noise', 0.25e-3, 'tracker position noise, per axis standard deviation', 'm', min=0.0),
    Param('tangent_noise', math.radians(0.3), 'tracker tangent noise, standard deviation', 'rad', min=0.0),
    Param('seed', 1, 'random seed of the tracker noise', min=0),
]
