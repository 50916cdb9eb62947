# Simulated rig: drives, true needle, Aurora-like tracker. SI units.
sim_plant:
  ros__parameters:
    true_curvature: 7.8125     # [1/m] (phantom: radius 12.8 cm)
    tracker_rate: 40.0         # [Hz]
    position_noise: 0.00025    # per axis [m]
    tangent_noise: 0.005235987755982988  # [rad] (0.3 deg)
    seed: 1
