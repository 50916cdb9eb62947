# Sim profile of the controller, read after config/needle_controller.yaml.
needle_controller:
  ros__parameters:
    # RELAXED: the sim's tracker registers once, when its graph starts (needle at rest at
    # entry); tests that send several goals to one graph do not register between them.
    # The rig (config/needle_controller.yaml) refuses a goal without a registration since
    # the previous goal.
    require_registration: false
