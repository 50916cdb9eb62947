"""Experiment tooling: node processes, experiment runner, reports, rig tools."""
