"""Parameters of the controller node (config/needle_controller.yaml), paper names."""
import math

from needle_common.param_spec import Param

SPEC = [
    Param('law', 'boundary_layer', 'control law for point goals: sign (5), boundary_layer (19), rotation_limited (21)',
          choices=('sign', 'boundary_layer', 'rotation_limited')),
    Param('lambda1', 0.005, 'insertion speed lambda1 of (5)', 'm/s', min=0.0, max=0.05, min_exclusive=True),
    Param('lambda2', 2 * math.pi, 'rotation speed lambda2 of (5)', 'rad/s', min=0.0, max=50.0, min_exclusive=True),
    Param('epsilon', math.radians(10), 'boundary layer thickness epsilon of (19)', 'rad', min=0.0, max=math.pi,
          min_exclusive=True),
    Param('theta_max', math.radians(270), 'rotation limit theta_max of (21)', 'rad', min=0.0, min_exclusive=True),
    Param('alpha', math.radians(45), 'unwinding threshold alpha of (21)', 'rad', min=0.0),
    Param('k_p', 2.0, 'insertion gain k_p of the tracking law (22)', '1/s', min=0.0),
    Param('curvature', 1 / 0.128, 'expected path curvature k, only for the bound (14) and reachability (6)', '1/m',
          min=0.0, min_exclusive=True),
    Param('rate', 100.0, 'command and status publishing rate', 'Hz', min=1.0, max=1000.0),
    Param('state_timeout', 0.1, 'tip state older than this commands zero', 's', min=0.0, max=5.0,
          min_exclusive=True),
    Param('max_insertion_depth', 0.15, 'insertion depth limit of any goal', 'm', min=0.0, max=0.5,
          min_exclusive=True),
]
