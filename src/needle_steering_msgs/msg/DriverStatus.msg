# State of the robot driver for its clients: whether commands move the drives.
# Published by robot_driver at 10 Hz and at once on every lifecycle transition; the
# controller ends a goal when motion stays disabled (or this goes silent) too long.
std_msgs/Header header

# True while a command moves the drives: the node ACTIVE, the master enabled (not
# halted) and every drive OPERATION_ENABLED.
bool motion_enabled

# The driver's lifecycle state: unconfigured, inactive, active or finalized.
string lifecycle

# Why motion is disabled, for humans ('' while motion_enabled).
string reason
