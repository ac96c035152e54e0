"""Static equilibrium of a particle model, by every solver the project has.

* :mod:`.solve`           - :func:`solve_static`: one interface, ill-posed problems refused
* :mod:`.result`          - :class:`StaticResult` and the progress-callback convention
* :mod:`.relaxation`      - the paper's dynamic relaxation (DR) and dynamic load increment (DLI)
* :mod:`.pseudo_dynamic`  - adaptive dynamic relaxation (ADR) and kinetic damping (KD)
* :mod:`.newton_krylov`   - load-stepped Newton with Krylov linear solves (:mod:`.krylov`)
* :mod:`.tangent`         - the tangent of the discrete force: matrix-free and assembled
* :mod:`.preconditioners` - block Jacobi, two-level, AMG, ... for the Krylov solves
"""
from .relaxation import solve_dynamic
from .result import StaticResult
from .solve import STATIC_METHODS, solve_static

__all__ = ["STATIC_METHODS", "StaticResult", "solve_dynamic", "solve_static"]
