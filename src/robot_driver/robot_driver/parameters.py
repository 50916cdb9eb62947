"""Parameters of the driver node (config/robot_driver.yaml)."""
from needle_common.param_spec import Param

SPEC = [
    Param('command_timeout', 0.1, 'no command for this long means zero velocity on both axes', 's', min=0.0,
          max=1.0, min_exclusive=True),
]
