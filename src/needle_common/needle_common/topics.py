"""Topic, action and frame names of the graph (docs/architecture.md)."""
TRACKER_SAMPLE = '/tracker/tip_sample'
JOINT_STATES = '/robot/joint_states'
TIP_STATE = '/estimator/tip_state'
NEEDLE_COMMAND = '/needle/command'
CONTROLLER_STATUS = '/controller/status'
CONTROLLER_TARGET = '/controller/target'
STEER_ACTION = '/controller/steer'
GROUND_TRUTH = '/sim_plant/ground_truth'
DIAGNOSTICS = '/diagnostics'

BASE_FRAME = 'needle_base'
INSERTION_JOINT = 'insertion'
ROTATION_JOINT = 'rotation'
