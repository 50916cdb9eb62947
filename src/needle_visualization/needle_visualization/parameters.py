"""Parameters of the markers node (config/needle_visualization.yaml), SI units."""
from needle_common.param_spec import Param

SPEC = [
    Param('rate', 5.0, 'marker rate: a viewer needs no more, and the host has other work', 'Hz',
          min=0.1, max=30.0),
    Param('path_spacing', 0.0005, 'a path point is kept once the tip moved this far from the last',
          'm', min=0.0, min_exclusive=True),
    Param('path_max_points', 2000, 'path points kept (the latest)', min=2),
    Param('torus_period', 2.0,
          'the torus (6), large and changing only with the curvature, is sent this often '
          '(and at once when the curvature changes)', 's', min=0.0, min_exclusive=True),
]
