"""Patch tests: an affine displacement field is reproduced exactly by every element.

Linear: boundary nodes get u = A x + c, the interior is solved from K u = 0 and must
equal the affine field.  Nonlinear (SVK): for the same affine field the internal force
at interior nodes vanishes (homogeneous stress is in equilibrium), on a mesh with
non-uniform element sizes so that the test is not trivially symmetric.
"""
import numpy as np
import pytest
import scipy.sparse.linalg as spla

from continuum.regions import Region
from continuum.scene import Support
from fem_reference import build_model, internal_force, stiffness
from continuum.material import STEEL

INF = np.inf
ELEMENTS = ("hex1", "hex2", "hexs2")
A_GRAD = np.array([[1.0, 0.3, -0.2], [0.1, -0.5, 0.4], [0.25, 0.2, 0.6]]) * 1e-3
C_SHIFT = np.array([1e-5, -2e-5, 3e-5])


def _model(element):
    # planes at 0.013 and 0.031 make the element sizes non-uniform
    sup = [Support(Region((0.013, -INF, -INF), (0.031, INF, INF)), (0,))]
    return build_model((0.04, 0.01, 0.012), 0.006, element, sup, [], STEEL)


def _affine(model):
    x = model.basis.doflocs
    return ((A_GRAD @ x).T + C_SHIFT).ravel()


def _boundary_nodes(model):
    x = model.basis.doflocs
    on = np.zeros(x.shape[1], bool)
    for d in range(3):
        on |= np.isclose(x[d], 0.0) | np.isclose(x[d], model.size[d])
    return np.flatnonzero(on)


@pytest.mark.parametrize("element", ELEMENTS)
def test_linear_patch(element):
    model = _model(element)
    K = stiffness(model).tocsr()
    exact = _affine(model)
    bdofs = (3 * _boundary_nodes(model)[:, None] + np.arange(3)).ravel()
    inner = np.setdiff1d(np.arange(model.n_dof), bdofs)
    assert inner.size > 0
    rhs = -K[inner][:, bdofs] @ exact[bdofs]
    u_inner = spla.spsolve(K[inner][:, inner].tocsc(), rhs)
    assert np.max(np.abs(u_inner - exact[inner])) < 1e-9 * np.max(np.abs(exact))


@pytest.mark.parametrize("element", ELEMENTS)
def test_svk_patch_interior_equilibrium(element):
    model = _model(element)
    u = _affine(model) * 50.0  # 5 % strains: clearly nonlinear
    f = internal_force(model, u)
    bnodes = _boundary_nodes(model)
    inner_nodes = np.setdiff1d(np.arange(model.basis.N), bnodes)
    f_inner = f.reshape(-1, 3)[inner_nodes]
    assert np.max(np.abs(f_inner)) < 1e-8 * np.max(np.abs(f))
    # total force on the boundary balances
    assert np.max(np.abs(f.reshape(-1, 3).sum(axis=0))) < 1e-8 * np.max(np.abs(f))
