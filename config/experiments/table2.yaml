# Table II of the paper: target hitting in ex vivo liver (Sec. IX-B). SI units.
name: table2
title: "Table II: target hitting in liver"
plant:
  true_curvature: 2.5      # 1/m: radius 40 cm
controller:
  law: boundary_layer
  lambda1: 0.005
  lambda2: 6.283185307179586
  epsilon: 0.17453292519943295
  curvature: 2.5
estimator:
  curvature: 2.5
repetitions: 1
seed: 2
goals:
  - {target: [0.0000, 0.0000, 0.100], paper_error: 0.0004}
  - {target: [0.0075, 0.0075, 0.100], paper_error: 0.0005}
  - {target: [-0.0075, -0.0075, 0.100], paper_error: 0.0001}
  - {target: [-0.0075, 0.0075, 0.100], paper_error: 0.0008}
  - {target: [0.0075, -0.0075, 0.100], paper_error: 0.0002}
