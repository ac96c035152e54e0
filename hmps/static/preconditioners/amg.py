"""Smoothed-aggregation AMG (pyamg, rigid-body near-null space) as a preconditioner of the
HMPS tangent: of the Hex1 stiffness on the particle lattice (``"fem"``) or of the
assembled HMPS tangent at u = 0 (``"tangent"``)."""
import numpy as np

from continuum.kinematics import rigid_body_modes

from .. import tangent as tg
from .lattice_fem import lattice_stiffness


def amg_preconditioner(model, kind: str, ea=None, diag_fixed=None, amg_options=None):
    """``(apply, info)`` of one V-cycle of SA-AMG of the ``kind`` ("fem" | "tangent") matrix."""
    import pyamg
    K = lattice_stiffness(model) if kind == "fem" else tg.assemble_tangent(model, ea=ea)
    if diag_fixed is None:
        diag_fixed = float(np.median(K.diagonal()))
    K = tg.apply_supports(K, model.mask, diag_fixed)
    opts = dict(B=rigid_body_modes(model.X0), strength=("symmetric", {"theta": 0.0}),
                smooth=("jacobi", {"omega": 4.0 / 3.0, "degree": 1}),
                presmoother=("gauss_seidel", {"sweep": "symmetric", "iterations": 1}),
                postsmoother=("gauss_seidel", {"sweep": "symmetric", "iterations": 1}),
                max_coarse=500)
    opts.update(amg_options or {})
    ml = pyamg.smoothed_aggregation_solver(K, **opts)
    M = ml.aspreconditioner(cycle="V")
    return M.matvec, dict(nnz=int(K.nnz), levels=len(ml.levels),
                          operator_complexity=float(ml.operator_complexity()), diag_fixed=diag_fixed)
