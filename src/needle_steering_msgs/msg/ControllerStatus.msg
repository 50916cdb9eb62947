# State of the sliding-mode controller, published at its command rate.
# header.frame_id needle_tip, the frame of the error e.
std_msgs/Header header

uint8 STATE_IDLE = 0       # no goal; commands zero
uint8 STATE_STEERING = 1   # a goal is active and the needle is moving
uint8 STATE_HOLDING = 2    # a goal is active but the tip state is stale, NaN or invalid; commands zero
uint8 STATE_DONE = 3       # the last goal ended (see reason); commands zero
uint8 STATE_REFUSED = 4    # the last goal was refused before any motion (see reason)
uint8 state

# Why the controller is in this state, for humans (e.g. "e_z <= 0: error stopped
# decreasing", "tip state stale: 0.134 s old > timeout 0.100 s").
string reason

# Control law in use: "sign" (5), "boundary_layer" (19), "rotation_limited" (21),
# "trajectory" (22).
string law

# Manifold variable sigma = atan2(e_x, -e_y) of eq. (4) [rad], in [-pi, pi].
float64 sigma

# Target error e = R^T (p_d - p) of eq. (2), in the tip frame [m], and its norm [m].
geometry_msgs/Vector3 error
float64 error_norm

# Base rotation theta of eq. (20) [rad] since the goal's start (from the tip state) and
# the switch W of eq. (21).
float64 theta
bool rotation_unwinding

# Theoretical error bound beta_1 / k of eq. (14) [m] for the current gains and
# curvature estimate (the tip state's curvature, else the controller's `curvature`
# parameter); NaN when lambda2/lambda1 <= k (the bound does not hold; reason then
# carries a WARNING).
float64 beta

# The command sent with this status: u1 [m/s], u2 [rad/s].
float64 u1
float64 u2
