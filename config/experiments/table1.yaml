# Table I of the paper: target hitting in phantom (Sec. IX-B). SI units.
name: table1
title: "Table I: target hitting in phantom"
plant:                     # sim_plant parameter overrides
  true_curvature: 7.8125   # 1/m: radius 12.8 cm
controller:                # needle_controller parameter overrides (law (19))
  law: boundary_layer
  lambda1: 0.005
  lambda2: 6.283185307179586
  epsilon: 0.17453292519943295
  curvature: 7.8125
estimator: {}
repetitions: 1
seed: 1
goals:                     # targets in the initial tip frame [m]; paper_error [m] from Table I
  - {target: [-0.020, -0.020, 0.085], paper_error: 0.0004}
  - {target: [0.000, -0.020, 0.085], paper_error: 0.0002}
  - {target: [0.020, -0.020, 0.085], paper_error: 0.0004}
  - {target: [-0.020, 0.000, 0.085], paper_error: 0.0005}
  - {target: [0.000, 0.000, 0.085], paper_error: 0.0013}
  - {target: [0.020, 0.000, 0.085], paper_error: 0.0003}
  - {target: [-0.020, 0.020, 0.085], paper_error: 0.0004}
  - {target: [0.000, 0.020, 0.085], paper_error: 0.0003}
  - {target: [0.020, 0.020, 0.085], paper_error: 0.0003}
