# Registration of the tracker's frame to needle_base, the initial tip frame that
# targets are given in (Rucker et al. 2013, Sec. IX-B). Published by the tracker
# node (transient local: a late subscriber gets the latest) each time it is taken.
#
# header.stamp     when it was taken (the last averaged sample's measurement time)
# header.frame_id  the tracker's frame (aurora: the field generator)
std_msgs/Header header

# The frame registered: needle_base.
string child_frame_id

# Pose of child_frame_id in header.frame_id [m]: its origin is the averaged tip coil
# position, its z axis the averaged coil axis (tangent), its roll from the rotation
# joint's angle and the bevel offset.
geometry_msgs/Transform transform

# Samples averaged, and their spread: RMS distance of the positions from their mean [m]
# and RMS angle of the tangents from their mean [rad].
uint32 samples
float64 position_spread
float64 tangent_spread

# Joint positions when it was taken (insertion [m], rotation [rad]) and the bevel
# offset [rad] (angle of the tip's y axis at rotation joint zero about the tangent,
# from the tracker frame's reference direction; from the curvature calibration).
float64 insertion_joint
float64 rotation_joint
float64 bevel_offset
