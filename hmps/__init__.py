"""Hamiltonian MPS (HMPS) particle solver for 3-D elastic bodies (St. Venant–Kirchhoff).

Layout (each module does one thing):

* :mod:`hmps.material`  - the material law's constants (E, nu, rho -> mu, lam, c)
* :mod:`hmps.lattice`   - particles on a box lattice, regions of them
* :mod:`hmps.neighbors` - fixed neighbourhoods, weights (eq. 4), shape matrices (eq. 6)
* :mod:`hmps.kernels`   - Numba kernels: F (eq. 5), S (eq. 7), force (eq. 9), viscosity (eq. 12)
* :mod:`hmps.model`     - the problem set-up: a body with supports and loads
* :mod:`hmps.integrator`- symplectic Euler (eqs. 10-11), energies, residual, health checks
* :mod:`hmps.stability` - default time step and the discrete stability limit
* :mod:`hmps.static`    - dynamic relaxation and dynamic load increment; ``solve_static`` for all solvers
* :mod:`hmps.adaptive_dr`, :mod:`hmps.kinetic_damping`, :mod:`hmps.newton_krylov` - fast static solvers
* :mod:`hmps.tangent`, :mod:`hmps.lattice_fem` - the HMPS tangent and a lattice-FEM preconditioner
* :mod:`hmps.readout`, :mod:`hmps.fields` - read-outs, stresses, ``.vtu`` output
"""
from .errors import DivergenceError, InputError, NotConvergedError
from .lattice import Region, slab
from .material import STEEL, Material
from .model import ParticleModel
from .static import STATIC_METHODS, StaticResult, solve_dynamic, solve_static

__all__ = ["DivergenceError", "InputError", "NotConvergedError", "Region", "slab", "STEEL",
           "Material", "ParticleModel", "STATIC_METHODS", "StaticResult", "solve_dynamic", "solve_static"]
