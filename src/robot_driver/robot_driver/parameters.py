"""Parameters of the driver node (config/robot_driver.yaml): the bus and drive description."""
from .bus_config import SPEC

__all__ = ['SPEC']
