"""
Simulated needle rig.

CiA 402 drives on a python-can bus, the true tip through model (1), a simulated 5-DOF
tracker.
"""
