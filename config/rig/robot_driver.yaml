# Rig profile of the driver, read after config/robot_driver.yaml: values safe
# for hardware. Bounds (needle_bringup/rig_bounds.py checks them; bring-up
# refuses a rig start outside them):
#   bus.interface socketcan, bus.channel can0;
#   per drive heartbeat_period * bus.heartbeat_multiplier <= 0.2 s (a lost drive
#     is noticed within 200 ms), bus.heartbeat_multiplier >= 2 (one late heartbeat
#     is not a loss);
#   per drive 2 * bus.master_heartbeat_period <= consumer_heartbeat_timeout <= 0.2 s
#     (the drive stops within 200 ms of losing the master, and not on one late
#     heartbeat);
#   command_timeout <= 0.1 s.
# The drives' producer heartbeat (0x1017) and the master's heartbeat stay at
# config/robot_driver.yaml's 0.05 s: the master writes 0x1017 at configuration,
# replacing a drive's factory value (often 0: off), and 50 ms is within what
# CiA 402 drives accept (1 ms resolution).
# Bring the link up first: ip link set can0 up type can bitrate 1000000
robot_driver:
  ros__parameters:
    bus:
      interface: socketcan
      channel: can0
      heartbeat_multiplier: 3.0       # drive lost after 3 x 0.05 s = 150 ms of silence
    insertion:
      consumer_heartbeat_timeout: 0.15  # drive stops 150 ms after the master falls silent (0x1016)
    rotation:
      consumer_heartbeat_timeout: 0.15
