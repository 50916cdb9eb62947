# One 5-DOF sample of the electromagnetic coil in the needle tip (NDI Aurora):
# position and axis direction, no roll about the needle axis.
#
# header.stamp     time the tracker measured the sample (not the time it was published)
# header.frame_id  frame the sample is expressed in (needle_base: the initial tip frame)
std_msgs/Header header

# Coil position [m] in header.frame_id.
geometry_msgs/Point position

# Unit tangent of the coil = the tip z axis [unitless, norm 1] in header.frame_id.
geometry_msgs/Vector3 tangent

# Tracker's own quality figure: RMS fit error of the coil solution [m].
float64 rms_error

# False when the tracker reports the coil missing or out of volume; position and
# tangent are then meaningless (may be NaN) and must not be used.
bool visible

# Tracker frame counter (increments by one per tracker frame, 40 Hz on an Aurora);
# a gap shows dropped frames.
uint32 frame_number
