# CANopen master of the insertion and rotation drives (CiA 402). SI units: m, rad, s.
# Values shared by both profiles; the bus and the heartbeat timing are the
# profile's (config/sim/robot_driver.yaml, config/rig/robot_driver.yaml), which
# the node reads after this file.
robot_driver:
  ros__parameters:
    # autostart: true                # (node parameter, default true) configure + activate at start-up,
    #                                # retrying every 1 s; false: wait for ~/change_state (lifecycle)
    command_timeout: 0.1             # no command this long -> zero velocity on both axes [s]
    bus:
      bitrate: 1000000               # [bit/s]
      sync_period: 0.01              # SYNC, drive feedback on every SYNC [s] (100 Hz)
      master_node_id: 1              # node id of the master's heartbeat
      master_heartbeat_period: 0.05  # [s]
      sdo_timeout: 0.5               # a set-up SDO without answer this long is tried again [s]
      sdo_attempts: 3                # tries of one set-up SDO without answer (an abort is final)
      setup_timeout: 30.0            # deadline of a set-up of both drives (in parallel) [s]
      reconnect_period: 0.5          # a lost bus is opened again this often [s]
    insertion:                       # carriage on a lead screw
      node_id: 2
      heartbeat_period: 0.05         # drive heartbeat (0x1017, written by the master at configuration) [s]
      pitch: 0.002                   # lead screw [m/rev]
      counts_per_rev: 4096           # motor encoder
      gear_ratio: 1.0                # motor revs per screw rev
      max_velocity: 0.02             # [m/s]
      max_acceleration: 0.5          # [m/s^2]
      min_position: 0.0              # soft limits of the carriage travel [m]
      max_position: 0.15
      following_tolerance: 0.002     # actual velocity (0x606C) may leave the target by this [m/s]
      following_time: 0.1            # ... this long, then both axes halt (following error) [s]
      # device_type: -1              # identity the set-up checks (0x1000, 0x1018:1, 0x1018:2);
      # vendor_id: -1                # -1 (default): not checked. Rig: set them to the drive's
      # product_code: -1
    rotation:                        # needle collet
      node_id: 3
      heartbeat_period: 0.05
      counts_per_rev: 4096
      gear_ratio: 1.0                # motor revs per collet rev
      max_velocity: 12.566370614359172  # [rad/s] (2 rev/s)
      max_acceleration: 1000.0       # [rad/s^2]
      following_tolerance: 1.0       # [rad/s]
      following_time: 0.1            # [s]
