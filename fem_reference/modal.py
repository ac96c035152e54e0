"""FEM modal analysis: the lowest eigenfrequencies of a scene's body with its supports.

``K x = w^2 M x`` on the free DOFs, with the small-strain stiffness of
:func:`fem_reference.linear.stiffness` and the consistent mass matrix
``M = rho int N_a N_b dV`` (same quadrature as the stiffness, exact on the box
elements), expanded to the interleaved vector numbering (DOF ``3 s + c``).  Solved by
``eigsh`` in shift-invert mode about a small negative shift (below every eigenvalue, so
that a body with rigid modes left free is solved too).
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import eigsh
from skfem import BilinearForm

from continuum.errors import InputError

from .linear import stiffness
from .model import FemModel


@BilinearForm
def _mass(u, v, w):
    return u * v


def mass_matrix(model: FemModel) -> sp.csr_matrix:
    """Consistent mass matrix (all DOFs, CSR), ``rho`` times the scalar mass in each component."""
    m = _mass.assemble(model.basis)
    return (model.material.rho * sp.kron(m, sp.identity(3), format="csr")).tocsr()


def eigenfrequencies(model: FemModel, k: int = 12, vectors: bool = False):
    """The ``k`` lowest eigenfrequencies [Hz] of the supported body (and the modes, full DOFs)."""
    free = model.free
    if not 0 < k < free.size:
        raise InputError("k", f"need 0 < k < {free.size} free DOFs, got {k}")
    K = stiffness(model)[free][:, free].tocsc()
    M = mass_matrix(model)[free][:, free].tocsc()
    # shift: 1e-6 of the stiffest diagonal-to-mass ratio's order, below every eigenvalue
    shift = -1e-6 * float(np.median(K.diagonal() / M.diagonal()))
    w2, X = eigsh(K, k=k, M=M, sigma=shift, which="LM")
    order = np.argsort(w2)
    f = np.sqrt(np.clip(w2[order], 0.0, None)) / (2 * np.pi)
    if not vectors:
        return f
    full = np.zeros((model.n_dof, k))
    full[free] = X[:, order]
    return f, full
