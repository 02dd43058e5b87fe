"""Workflows over many solves: sweeps and their point store, curves, calibration and the accuracy ladder."""
