# Tip state estimator (Sec. IX-A): error-state Kalman filter on SE(3). SI units.
needle_estimator:
  ros__parameters:
    curvature: 7.8125            # model (1) k [1/m]; the curvature calibration writes it
    curvature_sigma: 0.0         # > 0: k estimated online from curvature, this prior std [1/m]
    windup_at_100mm: 0.0         # > 0: windup state, twist friction holds at 100 mm [rad]
    windup_limit_sigma: 0.0      # > 0: the limit estimated online, this prior std [rad]
    windup_slip_ratio: 1.0       # twist after a slip / the limit; 1 no stick-slip
    position_noise: 0.00025      # tracker position noise, std per axis [m]
    tangent_noise: 0.005235987755982988  # tracker tangent noise, std per tilt axis [rad] (0.3 deg)
    insertion_slip: 0.001        # process noise [m/sqrt(m)]
    insertion_angle: 0.02        # process noise [rad/sqrt(m)]
    rotation_angle: 0.02         # process noise [rad/sqrt(rad)]
    time_position: 1.0e-05       # process noise [m/sqrt(s)]
    time_angle: 0.0001           # process noise [rad/sqrt(s)]
    windup_angle: 0.2            # process noise of the windup state [rad/sqrt(rad)]
    curvature_walk: 0.5          # process noise of the curvature state [1/m/sqrt(m)]
    gate_probability: 0.999      # innovation gate (chi-square, 5 DOF)
    feedback_timeout: 0.1        # joint states older than this: use the commands [s]
    initial_roll: 0.0            # roll guess [rad]; the needle starts in needle_base
    initial_roll_sigma: 0.05     # [rad]; 1.8138 = roll unknown
    max_prediction_time: 0.1     # no fused sample for longer: state invalid; commands extrapolated no further [s]
    max_joint_age: 0.1           # no joint state for longer: joints unknown, state invalid [s]
    future_tolerance: 0.05       # samples stamped further ahead of the clock are dropped [s]
    max_sample_age: 1.0          # samples older than this at the clock are dropped [s]
    max_consecutive_rejections: 20  # then reacquiring: state invalid until a sample gates again
    reinit_samples: 8            # ... or this many agreeing samples
    reinit_span: 0.15            # ... spanning at least this long [s] re-initialise the filter
    target_acceleration_noise: 0.0001  # target coil filter [m/s^1.5] (tissue deformation, Sec. IX-D)
    target_timeout: 1.0          # target coil filter: restart after a longer gap [s]
    rate: 100.0                  # tip state rate [Hz]
