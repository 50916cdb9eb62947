# Trajectory following in liver (Sec. IX-C, eq. 24, Fig. 6-7): law (22), k_p = 2 /s, 22 s.
name: trajectory_liver
title: "Trajectory (24) in liver"
plant:
  true_curvature: 2.5
controller:
  law: boundary_layer      # the rotation law inside (22)
  lambda1: 0.005
  lambda2: 6.283185307179586
  epsilon: 0.17453292519943295
  k_p: 2.0
  curvature: 2.5
estimator:
  curvature: 2.5
repetitions: 1
seed: 4
goals:
  # p_d(t) = [A t sin(w t), A t (cos(w t) - 1), B t]; A [m/s^2], B [m/s], w [rad/s]
  - {trajectory: {form: eq24, A: 0.0003, B: 0.003, w: 0.03, duration: 22.0, step: 0.05}}
