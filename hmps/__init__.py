"""Hamiltonian MPS (HMPS) particle solver for 3-D elastic bodies (St. Venant–Kirchhoff).

Layers (each imports only the ones above it and :mod:`continuum`):

* :mod:`hmps.setup`    - lattice, neighbourhoods (eqs. 4, 6), the :class:`ParticleModel`
* :mod:`hmps.kernels`  - Numba kernels: F (eq. 5), S (eq. 7), force (eq. 9), viscosity (eq. 12), step
* :mod:`hmps.dynamics` - symplectic Euler (eqs. 10-11), the stability limit
* :mod:`hmps.static`   - static solvers (DR, DLI, ADR, KD, Newton-Krylov), tangent, preconditioners
* :mod:`hmps.analysis` - read-outs, stress fields and ``.vtu``, modal analysis

(:mod:`hmps.kernels` sits below :mod:`hmps.setup`: the model builds the kernels' data.)
Compiled kernels are cached per version of these sources (:mod:`hmps._numba_cache`).
"""
from . import _numba_cache  # noqa: F401  (before any kernel module: sets Numba's cache folder)
from continuum.errors import DivergenceError, InputError, NotConvergedError
from continuum.material import STEEL, Material
from continuum.regions import Region, slab

from .setup.model import ParticleModel
from .static import STATIC_METHODS, StaticResult, solve_dynamic, solve_static

__all__ = ["DivergenceError", "InputError", "NotConvergedError", "Region", "slab", "STEEL",
           "Material", "ParticleModel", "STATIC_METHODS", "StaticResult", "solve_dynamic", "solve_static"]
