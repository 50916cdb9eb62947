"""ROS node of the CAN drive master (skeleton: declares and validates its parameters)."""
from rclpy.node import Node

from needle_common.node_main import main_for
from needle_common.ros_params import declare

from .parameters import SPEC


class DriverNode(Node):
    """Declares the parameters of config/robot_driver.yaml and validates them."""

    def __init__(self):
        super().__init__('robot_driver')
        self.params = declare(self, SPEC)


main = main_for(DriverNode)
