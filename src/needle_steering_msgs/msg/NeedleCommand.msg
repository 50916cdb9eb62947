# Velocity command for the two needle axes (the inputs of model (1)).
#
# header.stamp     time the command was computed; the driver treats a command older
#                  than its watchdog timeout as zero
# header.frame_id  needle_tip: u1 is along, u2 about its z axis (the needle axis)
std_msgs/Header header

# Insertion velocity u1 along the needle axis [m/s] (positive = deeper).
float64 u1

# Axial rotation velocity u2 of the needle base about its axis [rad/s]
# (positive = counter-clockwise seen from the tip looking back, right-handed about +z).
float64 u2
