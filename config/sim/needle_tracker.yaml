# Sim profile of the tracker node, read after config/needle_tracker.yaml: the
# sim plant's Aurora emulator on a pty (sim_plant aurora.device links to it;
# the experiment graph gives each run a link of its own).
needle_tracker:
  ros__parameters:
    device: /tmp/needle_steering_aurora
    target_handle: 11                # the emulator's target coil (Sec. IX-D experiments)
    frame_clock:
      latency: 0.004                 # the sim plant's tracker.latency: measurement to reply
    registration:
      on_start: true                 # every sim graph starts with the needle at rest at entry
    # phi0 of the emulator's field generator (sim_plant aurora.field_generator.rpy
    # [0.4, -0.3, 2.0]): needle_tracker.registration.bevel_offset of its true
    # needle_base; on a rig the curvature calibration's insertion measures it
    bevel_offset: -0.4292036732
