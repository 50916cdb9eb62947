# Rig profile of the tracker node, read after config/needle_tracker.yaml: an NDI
# Aurora on a USB-serial port. The operator registers (~/register) with the
# needle at rest at its entry point before each goal; bevel_offset comes from
# the curvature calibration's insertion (calibrate_curvature --write).
needle_tracker:
  ros__parameters:
    device: /dev/ttyUSB0
    registration:
      on_start: false
