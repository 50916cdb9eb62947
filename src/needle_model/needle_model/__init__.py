"""Pure kinematic model of a bevel-tipped needle (Rucker et al. 2013, eq. 1-3, 7-9)."""
