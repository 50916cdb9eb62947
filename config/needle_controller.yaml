# Sliding-mode controller (Rucker et al. 2013). SI units: m, rad, s.
needle_controller:
  ros__parameters:
    law: boundary_layer        # sign (5) | boundary_layer (19) | rotation_limited (21)
    lambda1: 0.005             # insertion speed [m/s] (Sec. IX-B: 5 mm/s)
    lambda2: 6.283185307179586 # rotation speed [rad/s] (2 pi)
    epsilon: 0.17453292519943295  # boundary layer [rad] (10 deg)
    theta_max: 4.71238898038469   # (21) rotation limit [rad] (270 deg)
    alpha: 0.7853981633974483     # (21) unwinding threshold [rad] (45 deg)
    k_p: 2.0                   # (22) insertion gain [1/s] (Sec. IX-C)
    curvature: 7.8125          # expected k [1/m] (1/0.128 m, phantom) for bound (14) and torus (6) only
    rate: 100.0                # command rate [Hz]
    state_timeout: 0.1         # tip state older than this -> zero command [s]
    max_insertion_depth: 0.15  # [m]
