"""A locking-free linear reference for nearly incompressible material (nu -> 0.5).

Selective reduced integration (SRI, Hughes 1980) on the triquadratic Hex2: the small-strain
energy ``mu (grad u : grad u + grad u : grad u^T) + lam (div u)^2`` is split into its mu
part, integrated with the element's full 3x3x3 Gauss rule (exact on box elements, so no
hourglass modes), and its lam part, integrated with 2x2x2 Gauss points: the volume
constraint is then imposed at 8 points an element instead of 27, which the 81 DOFs of
a Hex2 can meet without locking (the Q2 / 2x2x2 pair is the 3-D analogue of the stable
Q9/4 element).  At nu = 0.3 SRI and full integration converge to the same answer (the
reduced rule is exact for the volumetric term of an affine field, and both are
consistent); at nu -> 0.5 full integration over-stiffens.  Both are measured against each
other in ``studies/stability_incompressible.py``.
"""
from __future__ import annotations

import numpy as np
from skfem import CellBasis

from continuum.errors import InputError

from .assembly import linear_element_chunks, linear_element_matrices
from .elements import element_spec, gradients
from .linear import solve_system
from .model import FemModel

REDUCED_INTORDER = 3  # scikit-fem intorder 3 -> 2x2x2 Gauss points (see .elements)


def _reduced_gradients(model: FemModel):
    if model.element != "hex2":
        raise InputError("element", f"selective reduced integration is set up for hex2, got {model.element!r}")
    reduced = CellBasis(model.mesh, element_spec("hex2").factory(), intorder=REDUCED_INTORDER)
    return gradients(reduced), reduced.dx


def sri_stiffness(model: FemModel):
    """Global SRI stiffness (CSR, all dofs) of a Hex2 model: mu part full, lam part 2x2x2."""
    model.require_one_material("selective reduced integration")
    G_r, dx_r = _reduced_gradients(model)
    mat = model.material
    k_mu = linear_element_matrices(model.G, model.dx, mat.mu, 0.0)
    k_lam = linear_element_matrices(G_r, dx_r, 0.0, mat.lam)
    return model.scatter.matrix(k_mu + k_lam)


def sri_element_chunks(model: FemModel):
    """SRI element matrices of a Hex2 model, yielded as ``(slice, k)`` (the two rules chunk alike)."""
    model.require_one_material("selective reduced integration")
    G_r, dx_r = _reduced_gradients(model)
    mat = model.material
    for (s, k_mu), (_, k_lam) in zip(linear_element_chunks(model.G, model.dx, mat.mu, 0.0),
                                     linear_element_chunks(G_r, dx_r, 0.0, mat.lam)):
        yield s, k_mu + k_lam


def solve_linear_sri(model: FemModel, rtol: float = 1e-8) -> np.ndarray:
    """Displacement vector (all dofs) of the linear problem with the SRI stiffness (assembled into
    the model's reduced pattern and solved by its direct solver, :func:`.linear.solve_system`)."""
    u, _, _ = solve_system(model, model.f_ext, "direct", rtol, chunks=sri_element_chunks(model))
    return u
