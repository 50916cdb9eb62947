"""
Parameters of the driver node (config/robot_driver.yaml).

The bus and drive description, and the node's own.
"""
from needle_common.param_spec import Param

from .bus_config import SPEC

#: Parameters of the node itself, not of the bus (``bus_config.load`` takes SPEC's only).
NODE_SPEC = [
    Param('autostart', True,
          'configure and activate at start-up, retrying every second until active '
          '(no lifecycle manager needed); false: wait for ~/change_state'),
]

__all__ = ['NODE_SPEC', 'SPEC']
