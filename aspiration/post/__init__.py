"""Plots of a results directory (aspirate plot)."""
