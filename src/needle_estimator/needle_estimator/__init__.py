"""Tip pose estimation for a bevel-tipped needle from 5-DOF tracker samples (Sec. IX-A)."""
