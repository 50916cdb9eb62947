# Table III: target hitting while the tissue deforms and the target moves (Sec. IX-D).
# The simulated target coil moves by `displacement` [m] during the insertion and the
# estimator filters its coil samples (/tracker/target) into the target the controller
# follows (/controller/target). SI units.
name: table3_deformation
title: "Table III: tip errors with deformation"
plant:
  true_curvature: 7.8125
controller:
  law: boundary_layer
  lambda1: 0.005
  lambda2: 6.283185307179586
  epsilon: 0.17453292519943295
  curvature: 7.8125
estimator: {}
repetitions: 1
seed: 5
goals:
  - {target: [0.010, -0.015, 0.090], moving: {displacement: [0.0, -0.0085, 0.0032], start: 2.0, duration: 8.0}, paper_error: 0.0014}
  - {target: [-0.010, -0.010, 0.085], moving: {displacement: [0.0, -0.0061, 0.0022], start: 2.0, duration: 8.0}, paper_error: 0.0007}
  - {target: [0.000, -0.020, 0.095], moving: {displacement: [0.0020, -0.0109, 0.0020], start: 2.0, duration: 8.0}, paper_error: 0.0013}
  - {target: [0.015, 0.005, 0.090], moving: {displacement: [0.0, -0.0098, 0.0032], start: 2.0, duration: 8.0}, paper_error: 0.0009}
