"""Studies built on many solves: the fit to a measured curve, parameter sweeps, and the
half-space correction table."""
