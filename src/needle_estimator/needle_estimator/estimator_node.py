"""ROS node of the tip state estimator (skeleton: declares and validates its parameters)."""
from rclpy.node import Node

from needle_common.node_main import main_for
from needle_common.ros_params import declare

from .parameters import SPEC


class EstimatorNode(Node):
    """Declares the parameters of config/needle_estimator.yaml and validates them."""

    def __init__(self):
        super().__init__('needle_estimator')
        self.params = declare(self, SPEC)


main = main_for(EstimatorNode)
