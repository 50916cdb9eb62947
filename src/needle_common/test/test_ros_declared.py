"""The checker accepts exactly the parameters rclpy declares on every node by itself."""
import os

from needle_common.param_files import ROS_DECLARED
import rclpy
from rclpy.lifecycle import LifecycleNode
from rclpy.node import Node


def test_ros_declared_lists_what_rclpy_declares():
    context = rclpy.Context()
    rclpy.init(args=[], context=context, domain_id=1 + os.getpid() % 200)
    try:
        for node_class in (Node, LifecycleNode):
            node = node_class('declared_probe', context=context, start_parameter_services=False,
                              enable_rosout=False)
            try:
                names = node.list_parameters([], 0).names
                assert sorted(names) == sorted(ROS_DECLARED), node_class
            finally:
                node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
