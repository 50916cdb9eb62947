"""Support for the project's tests (a test dependency only, as launch_testing is in ROS 2)."""
