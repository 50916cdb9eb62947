# CANopen master of the insertion and rotation drives (CiA 402). SI units: m, rad, s.
# Simulation defaults: the bus is a python-can-remote server on loopback that the
# sim_plant process shares. On the rig: interface socketcan, channel can0,
# bitrate 1000000 (set on the link: ip link set can0 type can bitrate 1000000).
robot_driver:
  ros__parameters:
    # autostart: true                # (node parameter, default true) configure + activate at start-up,
    #                                # retrying every 1 s; false: wait for ~/change_state (lifecycle)
    command_timeout: 0.1             # no command this long -> zero velocity on both axes [s]
    bus:
      interface: remote              # rig: socketcan
      channel: ws://127.0.0.1:54321/ # rig: can0
      bitrate: 1000000               # [bit/s] (rig: 1 Mbit/s)
      sync_period: 0.01              # SYNC, drive feedback on every SYNC [s] (100 Hz)
      master_node_id: 1              # node id of the master's heartbeat
      master_heartbeat_period: 0.05  # [s]
      heartbeat_multiplier: 20.0     # drive lost after this many heartbeat periods of silence (rig: 3; 1 s tolerates stalls of this shared host)
      sdo_timeout: 0.5               # a set-up SDO without answer this long is tried again [s]
      sdo_attempts: 3                # tries of one set-up SDO without answer (an abort is final)
      setup_timeout: 30.0            # deadline of a set-up of both drives (in parallel) [s]
      reconnect_period: 0.5          # a lost bus is opened again this often [s]
    insertion:                       # carriage on a lead screw
      node_id: 2
      heartbeat_period: 0.05         # drive heartbeat (0x1017) [s]
      consumer_heartbeat_timeout: 0.5  # drive stops when the master is silent this long (0x1016) [s]; rig: 0.1-0.2 (0.5 tolerates this shared 2-core host)
      pitch: 0.002                   # lead screw [m/rev]
      counts_per_rev: 4096           # motor encoder
      gear_ratio: 1.0                # motor revs per screw rev
      max_velocity: 0.02             # [m/s]
      max_acceleration: 0.5          # [m/s^2]
      min_position: 0.0              # soft limits of the carriage travel [m]
      max_position: 0.15
      following_tolerance: 0.002     # actual velocity (0x606C) may leave the target by this [m/s]
      following_time: 0.3            # ... this long, then both axes halt (following error) [s]; rig: 0.1 (0.3 tolerates stalls of this shared host)
      # device_type: -1              # identity the set-up checks (0x1000, 0x1018:1, 0x1018:2);
      # vendor_id: -1                # -1 (default): not checked. Rig: set them to the drive's
      # product_code: -1
    rotation:                        # needle collet
      node_id: 3
      heartbeat_period: 0.05
      consumer_heartbeat_timeout: 0.5
      counts_per_rev: 4096
      gear_ratio: 1.0                # motor revs per collet rev
      max_velocity: 12.566370614359172  # [rad/s] (2 rev/s)
      max_acceleration: 1000.0       # [rad/s^2]
      following_tolerance: 1.0       # [rad/s]
      following_time: 0.3            # [s]; rig: 0.1 (0.3 tolerates stalls of this shared host)
