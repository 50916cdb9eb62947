"""ROS node of the sliding-mode controller (skeleton: declares and validates its parameters)."""
from rclpy.node import Node

from needle_common.node_main import main_for
from needle_common.ros_params import declare

from .parameters import SPEC


class ControllerNode(Node):
    """Declares the parameters of config/needle_controller.yaml and validates them."""

    def __init__(self):
        super().__init__('needle_controller')
        self.params = declare(self, SPEC)


main = main_for(ControllerNode)
