"""
Sliding-mode steering of bevel-tipped needles (Rucker et al. 2013).

Pure core (numpy only): ``sliding_surface`` (4), ``laws`` (5), (19)-(22),
``reachability`` (6), ``error_bound`` (14), ``termination`` (Sec. V-F),
``controller`` (one update: held-input integration, termination, command),
``closed_loop`` (fixed-rate simulation), ``exact_sign_law`` (event-exact
simulation of (5)), ``bound_study`` (Sec. VI), ``tracking_study`` (Sec.
VIII-C, Fig. 3), ``torus_study`` (the refusal near the torus (6)) and the
``design_study`` command line tool (matplotlib).
Only ``controller_node`` imports rclpy.
"""
