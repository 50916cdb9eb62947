# One sample of a desired tip trajectory p_d(t) for the tracking law (22).

# Time of this sample, from the start of the goal [s].
builtin_interfaces/Duration time_from_start

# Desired tip position p_d [m] in needle_base.
geometry_msgs/Point position

# Desired tip velocity dp_d/dt [m/s] in needle_base.
geometry_msgs/Vector3 velocity
