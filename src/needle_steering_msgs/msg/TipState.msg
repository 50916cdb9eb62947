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

# Insertion depth: distance travelled along the needle path since the start [m].
float64 insertion_depth

# Base rotation angle theta of eq. (20): integral of the axial rotation input u2 [rad].
float64 theta

# Path curvature k the estimator uses [1/m] (eq. 1).
float64 curvature

# Age of the newest fused tracker sample at header.stamp [s]: how long the state has
# been predicted by model (1) alone. 0 for ground truth.
float64 measurement_age

# False until the estimator has initialised from tracker samples, and while
# measurement_age exceeds the estimator's max_prediction_time (the tracker is silent):
# a controller must not act on a state with valid == false.
bool valid
