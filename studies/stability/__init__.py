"""Numerical-stability studies: time-step limit, spurious modes, near-incompressibility, extremes, viscosity."""
