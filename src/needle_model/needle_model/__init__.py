"""
Pure kinematic model of a bevel-tipped needle (Rucker et al. 2013, eq. 1-3, 7-9).

And the true needle of the simulated rig and offline studies (needle_truth):
model (1) with the disturbances of real tissue.
"""
