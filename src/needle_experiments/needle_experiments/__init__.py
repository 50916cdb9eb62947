"""Experiment tooling: node processes, recording, echo, bag info, experiment runner, reports."""
