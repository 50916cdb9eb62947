"""ROS glue shared by the needle steering nodes (parameters, node main, QoS, conversions)."""
