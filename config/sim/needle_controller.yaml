# Sim profile of the controller, read after config/needle_controller.yaml.
needle_controller:
  ros__parameters:
    require_registration: false  # the sim plant's tracker publishes no Registration: goals need none
