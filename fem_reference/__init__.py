"""FEM reference for hmps-vv: scikit-fem hexahedra, linear and St. Venant–Kirchhoff statics.

Typical use::

    from fem_reference import Region, Support, Load, build_model, solve_linear, region_average
    model = build_model((0.16, 0.02, 0.02), h=0.005, element="hexs2",
                        supports=[Support(Region((-inf,)*3, (0.004, inf, inf)))],
                        loads=[Load(Region((0.159, -inf, -inf), (inf, inf, inf)), (0, 0, -1.0))])
    res = solve_linear(model)
    tip = region_average(model, res.u, Region((0.159, -inf, -inf), (inf, inf, inf)), 2)
"""
from .closed_form import (axial_bar, cowper_shear_coefficient, euler_bernoulli_cantilever,
                          fixed_fixed_midspan, timoshenko_cantilever)
from .convergence import ConvergenceStudy, Richardson, fitted_rate, mesh_convergence, richardson
from .elements import ELEMENTS
from .linear import LinearResult, solve_linear, stiffness
from .mesh import box_mesh
from .model import FemModel, build_model
from .readout import node_average, probe, region_average
from .regions import Load, Region, Support
from .solvers import SolveInfo, solve
from .stress import quadrature_stresses, write_vtu
from .svk import StepReport, SvkResult, internal_force, solve_svk, tangent

__all__ = [
    "ELEMENTS", "ConvergenceStudy", "FemModel", "LinearResult", "Load", "Region", "Richardson",
    "SolveInfo", "StepReport", "Support", "SvkResult", "axial_bar", "box_mesh", "build_model",
    "cowper_shear_coefficient", "euler_bernoulli_cantilever", "fitted_rate", "fixed_fixed_midspan",
    "internal_force", "mesh_convergence", "node_average", "probe", "quadrature_stresses",
    "region_average", "richardson", "solve", "solve_linear", "solve_svk", "stiffness", "tangent",
    "timoshenko_cantilever", "write_vtu",
]
