"""Explicit dynamics of a particle model.

* :mod:`.integrator` - :class:`Stepper`: symplectic Euler (eqs. 10-11), energies, health checks
* :mod:`.limit`      - the default time step and the estimated stability limit (Lanczos)
* :mod:`.probe`      - the measured stability limit (free runs from noise, bisection)
"""
from .integrator import Stepper
from .limit import cfl_time_step, critical_time_step

__all__ = ["Stepper", "cfl_time_step", "critical_time_step"]
