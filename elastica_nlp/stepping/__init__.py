"""Paths of equilibria: the stepper with its events, force-controlled loading, the clamp limit."""
