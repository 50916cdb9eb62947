# Tip state estimator (Sec. IX-A). SI units.
needle_estimator:
  ros__parameters:
    curvature: 7.8125          # model (1) curvature k [1/m]; written by the curvature calibration
    position_noise: 0.00025    # tracker position noise per axis [m]
    tangent_noise: 0.005235987755982988  # tracker tangent noise [rad] (0.3 deg)
    rate: 100.0                # tip state rate [Hz]
