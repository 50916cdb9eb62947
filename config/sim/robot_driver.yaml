# Sim profile of the driver, read after config/robot_driver.yaml.
# The bus is a python-can-remote server on loopback that the sim_plant process
# hosts (sim_plant can.port). The heartbeat timing is RELAXED for a shared
# 2-core host, where other test runs and programs stall a process for several
# hundred milliseconds: with the rig's timing (config/rig/robot_driver.yaml)
# such a stall reads as a lost drive or a lost master and faults the drives
# (stalls of the whole host of about 0.5 s fault them at 0.5 s).
# Never use these values on hardware: a lost drive goes unnoticed for 1 s, and
# the drives run on for 1 s after the master dies.
robot_driver:
  ros__parameters:
    bus:
      interface: remote               # python-can-remote client
      channel: ws://127.0.0.1:54321/  # the sim plant's CAN server
      heartbeat_multiplier: 20.0      # RELAXED: drive lost after 20 x 0.05 s = 1 s of silence (rig: 3)
    insertion:
      consumer_heartbeat_timeout: 1.0  # RELAXED: drive stops 1 s after the master falls silent (rig: 0.15)
      following_time: 0.3            # RELAXED: a host stall delays the feedback the monitor judges (rig: 0.1)
    rotation:
      consumer_heartbeat_timeout: 1.0  # RELAXED, as insertion
      following_time: 0.3            # RELAXED, as insertion
