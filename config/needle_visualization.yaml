# Markers of an insertion (path, target, bound (14), torus (6)) for RViz. SI units.
needle_visualization:
  ros__parameters:
    rate: 5.0                  # marker rate [Hz]
    path_spacing: 0.0005       # a path point once the tip moved this far [m]
    path_max_points: 2000      # path points kept (the latest)
    torus_period: 2.0          # the torus is sent this often, and when k changes [s]
