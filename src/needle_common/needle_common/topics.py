"""
Topic, action, service and frame names of the graph (docs/architecture.md).

Names are relative, as ROS packages give them: a node started in namespace
``/rig1`` (``--ros-args -r __ns:=/rig1``) uses ``/rig1/joint_states``, and
in the root namespace ``/joint_states``. Bags and graph queries hold fully
qualified names: :func:`qualified`. The frames go on ``tf`` and ``tf_static``, the
relative names tf2 uses (``/tf`` and ``/tf_static`` in the root namespace).
"""
TRACKER_SAMPLE = 'tracker/tip_sample'
TRACKER_TARGET = 'tracker/target'
TRACKER_RAW_SAMPLE = 'tracker/raw_sample'
TRACKER_RAW_TARGET = 'tracker/raw_target'
TRACKER_REGISTRATION = 'tracker/registration'
TRACKER_REGISTER = 'needle_tracker/register'
JOINT_STATES = 'joint_states'
DRIVER_STATUS = 'robot/driver_status'
TIP_STATE = 'estimator/tip_state'
NEEDLE_COMMAND = 'needle/command'
CONTROLLER_STATUS = 'controller/status'
CONTROLLER_TARGET = 'controller/target'
STEER_ACTION = 'controller/steer'
ESTIMATOR_RESET = 'needle_estimator/reset'
GROUND_TRUTH = 'sim_plant/ground_truth'
TARGET_TRUTH = 'sim_plant/target_truth'
DIAGNOSTICS = 'diagnostics'
GOAL_TARGET = 'controller/goal_target'
TF = 'tf'
TF_STATIC = 'tf_static'
MARKERS = 'visualization/markers'

BASE_FRAME = 'needle_base'
TIP_FRAME = 'needle_tip'
TRACKER_FRAME = 'aurora'
#: the sim plant's true tip (ground truth), beside the estimated needle_tip
TRUE_TIP_FRAME = 'needle_tip_true'
INSERTION_JOINT = 'insertion'
ROTATION_JOINT = 'rotation'


def namespace(name: str) -> str:
    """Return ``name`` as a namespace: one leading '/', no trailing one ('/' for the root)."""
    return '/' + name.strip('/')


def qualified(name: str, ns: str = '/') -> str:
    """Return the fully qualified name of the relative ``name`` in namespace ``ns``."""
    return namespace(ns).rstrip('/') + '/' + name
