"""Parameters of the estimator node (config/needle_estimator.yaml)."""
import math

from needle_common.param_spec import Param

SPEC = [
    Param('curvature', 1 / 0.128, 'path curvature k of model (1) used for prediction', '1/m', min=0.0),
    Param('position_noise', 0.25e-3, 'tracker position noise, per axis standard deviation', 'm', min=0.0,
          min_exclusive=True),
    Param('tangent_noise', math.radians(0.3), 'tracker tangent noise, standard deviation', 'rad', min=0.0,
          min_exclusive=True),
    Param('rate', 100.0, 'tip state publishing rate (predicting between samples)', 'Hz', min=1.0, max=1000.0),
]
