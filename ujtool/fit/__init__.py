"""Fitting the model to measurements: calibration (friction, stretch, sensor pose), the
discrepancy workflow (diagnose) and the tables of their reports."""
