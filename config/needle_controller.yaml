# Sliding-mode controller (Rucker et al. 2013). SI units: m, rad, s.
# Kept in sync with needle_controller/parameters.py (tests check the names and values).
# Cross-parameter rules checked at start-up (exit 2 naming them):
#   alpha < theta_max;  lambda2 / rate / epsilon < 2 (law 19 sampled at rate);
#   (lambda2 / lambda1) * u1_max / rate / epsilon < 2 (law 22 sampled at rate).
# A warning (log, status, diagnostics) when lambda2 / lambda1 <= curvature: bound (14) void.
needle_controller:
  ros__parameters:
    law: boundary_layer        # point goals: sign (5) | boundary_layer (19) | rotation_limited (21)
    lambda1: 0.005             # insertion speed [m/s] (Sec. IX-B: 5 mm/s)
    lambda2: 6.283185307179586 # rotation speed [rad/s] (2 pi)
    epsilon: 0.17453292519943295  # boundary layer of (19), (21), (22) [rad] (10 deg)
    theta_max: 4.71238898038469   # (21) rotation limit [rad] (270 deg)
    alpha: 0.7853981633974483     # (21) unwinding threshold [rad] (45 deg), 0 < alpha < theta_max
    k_p: 2.0                   # (22) insertion gain [1/s] (Sec. IX-C)
    u1_max: 0.01               # (22) insertion speed limit [m/s] (10 mm/s)
    curvature: 7.8125          # expected k [1/m] (1/0.128 m, phantom) for bound (14) and torus (6) only
    rate: 100.0                # status rate and minimum command rate [Hz]; commands follow the tip
                               # states, so set it to the estimator's rate (the layer rules assume 1/rate)
    state_timeout: 0.1         # tip state older than this (header stamp vs node clock) -> zero command [s]
    hold_timeout: 5.0          # stale/invalid tip state this long (or driver silent this long in all) -> goal aborted [s]
    driver_timeout: 0.5        # driver status (10 Hz) or joint states older than this: hold, counted [s]
    success_tolerance: 0.001   # e_z <= 0 succeeds only with ||e|| within this (or bound (14)) [m]
    settle_time: 0.25          # success needs valid states without a hold this long before the end [s]
    max_unexplained_jump: 0.003  # tip estimate moving this much (+ 5 sigma) beyond the insertion -> goal aborted [m]
    tolerance: 0.0             # point goals stop at ||e|| <= this [m]; 0 = stop only at e_z <= 0 (Sec. V-F)
    max_insertion_depth: 0.15  # insertion depth limit of any goal, from its start [m]
    require_registration: true # refuse goals (NOT_REGISTERED) without a Registration on /tracker/registration
                               # taken since the previous goal ended (tracker ~/register before each goal;
                               # targets are in the initial tip frame, Sec. IX-B); the sim profile sets false
