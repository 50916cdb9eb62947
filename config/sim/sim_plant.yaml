# Sim profile only. Simulated rig: CAN drives, true needle, Aurora-like tracker, target coil. SI units.
sim_plant:
  ros__parameters:
    true_curvature: 7.8125        # [1/m] phantom: radius 12.8 cm; the graph does not read this
    can:
      port: 54321                 # CAN server on ws://127.0.0.1:PORT/ (robot_driver bus.channel)
      channel: sim_can            # virtual channel of the simulated drives
      bitrate: 1000000
      trace: ''                   # every frame on the bus to this file (.log candump, .asc, .blf, .csv); '' off
    insertion:                    # true mechanics (the driver's config describes the same robot)
      node_id: 2
      pitch: 0.002                # [m/rev]
      counts_per_rev: 4096
      gear_ratio: 1.0
      lag: 0.002                  # shaft velocity time constant [s]
    rotation:
      node_id: 3
      counts_per_rev: 4096
      gear_ratio: 1.0
      lag: 0.002
    step_period: 0.004            # simulation loop [s]; sub-steps of at most 1 ms
    tracker:
      rate: 40.0                  # [Hz]
      position_noise: 0.00025     # std per axis [m]
      tangent_noise: 0.005235987755982988  # std per tilt axis [rad] (0.3 deg)
      latency: 0.004              # measurement -> publication [s]
      dropout_probability: 0.005  # per sample
      dropout_duration: 0.05      # [s]
      outlier_probability: 0.002  # per sample
      outlier_magnitude: 0.005    # [m]
      seed: 1
      silent_from: -1.0           # tracker silent from this time after the start [s]; < 0 never
      silent_for: 0.0             # [s]
    disturbance:                  # all off by default
      torsion_tau: 0.0            # [s]
      curvature_slope: 0.0        # [1/m]
      buckle_start: -1.0          # [m]; < 0 never
      buckle_length: 0.0          # [m]
      # torsional windup: 0.785 rad (45 deg) at 100 mm is what some phantoms reach
      windup_at_100mm: 0.0        # [rad]; 0 none
      windup_slip_ratio: 1.0      # 1 no stick-slip; 0.5 the tip jumps back to half the limit
      curvature_variation: 0.0    # RMS relative; 0.1 = tissue layers bending 10 % more or less
      curvature_wavelength: 0.03  # [m]
      curvature_seed: 0
    target:                       # target coil (Sec. IX-D)
      enabled: false
      position: [0.0, 0.0, 0.085] # [m]
      displacement: [0.0, 0.0, 0.0]  # [m]
      start: 2.0                  # [s] after the insertion starts
      duration: 10.0              # [s]
    fault:
      axis: insertion             # insertion | rotation
      kind: none                  # none | emcy | following_error | silent | drop_rpdo | slow_sdo | mode_change
      duration: 0.3               # drop_rpdo: RPDOs ignored this long [s]
      sdo_delay: 0.2              # slow_sdo: every SDO answered this late [s]
      mode: 1                     # mode_change: mode of operation switched to (1 profile position)
      at_time: -1.0               # [s] after the insertion starts; < 0 only by service
    aurora:                       # NDI Aurora emulator on a pty (the tracker on the wire)
      device: /tmp/needle_steering_aurora  # symlink to the pty: the tracker node's device
      reply_formats: tx_bx        # tx_bx | tx | bx (the other answers ERROR01)
      tip_handle: 10              # port handle 0x0A
      target_handle: 11           # port handle 0x0B
      field_generator:            # frame aurora in needle_base
        position: [0.1, -0.15, 0.1]   # [m]
        rpy: [0.4, -0.3, 2.0]     # roll, pitch, yaw [rad]; R = Rz Ry Rx
      coil_axis: z                # local axis of the reported quaternion along the coil
      target_axis: [0.0, 0.0, 1.0]  # target coil axis in needle_base
      seed: 1                     # coil roll, crc_errors draws
      fault:
        kind: none                # none | coil_missing | out_of_volume | partly_out_of_volume |
                                  # crc_errors | silent | repeated_frames | field_generator |
                                  # slow_replies | link_closed
        at_time: -1.0             # [s] after the insertion starts; < 0 never by time
        duration: 0.5             # [s]
        coil: both                # tip | target | both (coil faults)
        crc_fraction: 0.5         # crc_errors: share of replies with a wrong CRC
        delay: 0.3                # slow_replies: each reply this late [s]
        same_data: false          # repeated_frames: the readings repeat too
    ground_truth_rate: 100.0      # [Hz]
