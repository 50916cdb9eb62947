"""Bag and topic tools standing in for rosbag2 and ros2cli: record, echo, bag_info."""
