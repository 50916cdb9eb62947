# NDI Aurora tracker node: 5-DOF tip (and target) coil samples; registration to
# needle_base (Sec. IX-B). SI units.
needle_tracker:
  ros__parameters:
    device: /dev/ttyUSB0         # the Aurora's serial device
    baud: 115200                 # set by COMM [Bd]
    tip_handle: 10               # port handle of the tip coil (0x0A)
    target_handle: 0             # port handle of the target coil; 0: none
    coil_axis: z                 # the coils' local axis along which they lie
    reply_format: tx             # tx (TX:0801) or bx (BX:0801)
    poll_period: 0.002           # [s]; a repeated frame is not published
    reconnect_period: 1.0        # after a link failure, reopen this often [s]
    reply_timeout: 2.0           # a poll unanswered this long: link silent, a new link process [s]
    connect_timeout: 15.0        # the connect sequence longer (INIT, break, INIT: 2 x 5 s) [s]
    frame_clock:
      window: 5.0                # frames received within this long are fitted [s]
      reset_tolerance: 0.005     # a frame earlier than the fit by more restarts it [s]
      latency: 0.0               # least measurement-to-reply delay, subtracted [s]
    registration:
      samples: 200               # visible tip samples averaged by ~/register: the tangent's
                                 # error times the depth is a lateral error (0.5 deg RMS per
                                 # sample, /sqrt(200): 0.06 mm at 100 mm)
      duration: 8.0              # longest ~/register waits for them [s] (200 at 40 Hz: 5 s)
      max_position_spread: 0.001 # RMS distance from the mean position; insertion motion [m]
      max_tangent_spread: 0.02   # RMS angle from the mean tangent; rotation motion [rad]
      max_joint_age: 0.5         # the latest joint state must be younger [s]
    bevel_offset: 0.0            # phi0 [rad], from the curvature calibration's insertion
