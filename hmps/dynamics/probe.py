"""The measured stability limit of the explicit integrator: free runs from noise, bisected.

A run counts as stable when it survives a number of steps from random initial
displacements (every mode excited) with the energy guard of :class:`~.integrator.Stepper`
on; the estimate it is compared with is :func:`hmps.dynamics.limit.critical_time_step`.
"""
import math

import numpy as np

from continuum.errors import DivergenceError

from ..setup.model import ParticleModel
from .integrator import Stepper


def run_from_noise(model: ParticleModel, dt: float, steps: int, chunk: int = 100,
                   amplitude: float = 1e-9, guard: bool = True):
    """Free run from random displacements (``amplitude`` l0, free DOFs; every mode excited);
    returns the :class:`Stepper`.  DivergenceError when it blows up (checked every ``chunk``)."""
    s = Stepper(model, dt)
    if not guard:
        s.energy_limit = math.inf
    s.u[:] = amplitude * model.l0 * np.random.default_rng(0).standard_normal(s.u.shape) * model.mask
    while s.steps < steps:
        s.advance(min(chunk, steps - s.steps))
    return s


def is_stable(model: ParticleModel, dt: float, steps: int) -> bool:
    """True if a free run from noise survives ``steps`` steps of size ``dt`` (energy guard on)."""
    try:
        run_from_noise(model, dt, steps)
    except DivergenceError:
        return False
    return True


def measured_time_step_limit(model: ParticleModel, guess: float, steps: int = 2000,
                             rtol: float = 0.001) -> float:
    """Largest stable dt by bisection (relative width ``rtol``), bracketed around ``guess``.

    A run counts as stable when it survives ``steps`` steps from noise: above the limit the
    highest mode grows by >= 1.03 a step at 1.0001x the limit (symplectic Euler's
    amplification), so 2000 steps reveal any step more than ~0.01 % too large.
    """
    lo, hi = 0.8 * guess, 1.25 * guess
    while not is_stable(model, lo, steps):
        lo, hi = 0.5 * lo, lo
    while is_stable(model, hi, steps):
        lo, hi = hi, 2.0 * hi
    while hi - lo > rtol * lo:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if is_stable(model, mid, steps) else (lo, mid)
    return lo
