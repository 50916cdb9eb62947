"""Markers of an insertion (the needle path, the target, bound (14), torus (6)) for RViz."""
