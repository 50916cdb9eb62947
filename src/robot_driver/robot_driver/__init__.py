"""CANopen CiA 402 master for the needle insertion and rotation drives, and the driver node."""
