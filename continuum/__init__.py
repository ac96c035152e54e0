"""What the particle solver and the FEM reference share: the continuum problem.

* :mod:`continuum.errors`      - InputError / DivergenceError / NotConvergedError
* :mod:`continuum.material`    - the St. Venant–Kirchhoff law (constants and array functions)
* :mod:`continuum.regions`     - axis-aligned regions in reference coordinates
* :mod:`continuum.scene`       - Support / Load / Readout / Scene: one vocabulary for both solvers
* :mod:`continuum.kinematics`  - rigid-body modes, and the ones supports leave free
* :mod:`continuum.closed_form` - closed-form solutions (bar, beams, elastica)
* :mod:`continuum.convergence` - observed orders, Richardson extrapolation and the GCI

Neither solver imports the other; both import this package.
"""
from .errors import DivergenceError, InputError, NotConvergedError
from .material import STEEL, Material
from .regions import Region, slab
from .scene import Load, Readout, Scene, Support

__all__ = ["DivergenceError", "InputError", "NotConvergedError", "STEEL", "Material", "Region", "slab",
           "Load", "Readout", "Scene", "Support"]
