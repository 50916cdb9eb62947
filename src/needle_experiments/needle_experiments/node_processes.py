"""The node processes of needle_bringup.processes, under the name tests and tools import."""
from needle_bringup.processes import command, NodeProcess, ros_env, wait_for

__all__ = ['NodeProcess', 'command', 'ros_env', 'wait_for']
