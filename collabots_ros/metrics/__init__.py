"""Experiment measurements (ground truth, never fed to robots): the formation metrics."""
