"""Figures: the paper's plots and the rod in its channel."""
