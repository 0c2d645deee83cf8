"""Studies over many paths: sweeps, sensitivities, measured histories and calibration."""
