"""ROS node of the simulated rig (skeleton: declares and validates its parameters)."""
from rclpy.node import Node

from needle_common.node_main import main_for
from needle_common.ros_params import declare

from .parameters import SPEC


class SimPlantNode(Node):
    """Declares the parameters of config/sim_plant.yaml and validates them."""

    def __init__(self):
        super().__init__('sim_plant')
        self.params = declare(self, SPEC)


main = main_for(SimPlantNode)
