# Full 6-DOF needle tip pose g = (R, p) of the unicycle model (1), with its uncertainty.
#
# header.stamp     time the state is valid for
# header.frame_id  needle_base (the initial tip frame; REP 103, metres, radians)
std_msgs/Header header

# Tip pose in header.frame_id: position p [m] and orientation R as a unit quaternion
# (the tip axes: z along the needle, the bevel curving the path towards -y).
geometry_msgs/Pose pose

# Row-major 6x6 covariance of the error state, ordering
#   [dp_x, dp_y, dp_z, dphi_x, dphi_y, dphi_z]
# dp: position error [m] in header.frame_id; dphi: rotation error [rad] in the tip frame,
# R_true = R_est * exp(hat(dphi)). Units m^2, m*rad, rad^2. All zero for ground truth.
float64[36] covariance

# Insertion joint position at header.stamp [m] (robot_driver's joint_states, the carriage's
# travel from the drive's zero): a goal's insertion depth is its change since the goal's start.
# From the drives, so a restart of the estimator or a re-initialisation changes nothing. 0 before
# the first joint state.
float64 insertion_depth

# Rotation joint angle at header.stamp [rad]: its change since a goal's start is theta of
# eq. (20), the integral of the axial rotation input u2.
float64 theta

# Path curvature k the estimator uses [1/m] (eq. 1).
float64 curvature

# Age of the newest fused tracker sample at header.stamp [s]: how long the state has
# been predicted by model (1) alone. 0 for ground truth.
float64 measurement_age

# False until the estimator has initialised from tracker samples; while measurement_age
# exceeds the estimator's max_prediction_time (the tracker is silent) or the latest joint state
# is older than its max_joint_age (the driver is silent); while the estimator reacquires after a run of
# rejected samples. A controller must not act on a state with valid == false.
bool valid
