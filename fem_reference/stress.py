"""Stress measures (PK2, Cauchy, von Mises) and .vtu output with meshio.

Stresses are evaluated at the quadrature points; element (cell) values are the
volume-weighted averages over an element's points, nodal values the mean of the cell
values of the elements sharing a vertex.  Cell averaging is used instead of an L2
projection because the projected von Mises stress overshoots (negative minima).
:func:`point_stresses` evaluates the same measures exactly at given points (the element's
own gradient there), for pictures and point checks that must not smear a stress gradient
over an element.  Each point takes its element's material (per-element Lame parameters of a
multi-material model, :attr:`~.model.FemModel.mu_e`).  ``kinematics="linear"`` uses the small-strain measures (PK2 = Cauchy
= C : eps), ``"green"`` the SVK law with F = I + grad u.
"""
from __future__ import annotations

import numpy as np

from continuum.errors import InputError

from continuum.material import cauchy, von_mises

from .assembly import deformation_gradient, svk_stress
from .elements import element_spec, gradients, vector_element_dofs
from .model import FemModel


def quadrature_stresses(model: FemModel, u: np.ndarray, kinematics: str = "green") -> dict:
    """F, PK2 S, Cauchy sigma and their von Mises values at every quadrature point."""
    ue = u[model.edofs].reshape(model.edofs.shape[0], -1, 3)
    return _measures(model, deformation_gradient(model.G, ue), kinematics, np.arange(model.edofs.shape[0]))


def point_stresses(model: FemModel, u: np.ndarray, points, kinematics: str = "green") -> dict:
    """F, PK2, Cauchy and von Mises stress at reference ``points`` (n, 3) inside the body,
    from the gradient of the element holding each point, evaluated at the point."""
    from skfem import CellBasis

    pts = np.atleast_2d(np.asarray(points, dtype=float))
    mesh = model.mesh
    cells = mesh.element_finder()(*pts.T)
    local = mesh.mapping().invF(pts.T[:, :, None], tind=cells)[:, :, 0].T  # reference coordinates
    local = np.round(local, 12)
    F = np.empty((len(pts), 3, 3))
    spec = element_spec(model.element)
    keys, group = np.unique(local, axis=0, return_inverse=True)
    for g, xi in enumerate(keys):
        sel = np.flatnonzero(group.ravel() == g)
        basis = CellBasis(mesh, spec.factory(), quadrature=(xi[:, None], np.ones(1)), elements=cells[sel])
        edofs = vector_element_dofs(basis)
        ue = u[edofs].reshape(len(sel), -1, 3)
        F[sel] = deformation_gradient(gradients(basis), ue)[:, 0]
    return _measures(model, F, kinematics, cells)


def _measures(model: FemModel, F: np.ndarray, kinematics: str, cells: np.ndarray) -> dict:
    """Stress measures at deformation gradients ``F`` (n, ..., 3, 3) of the elements ``cells`` (n,)."""
    if model.multi_material:  # the element's Lame parameters, broadcast over its points
        shape = (-1,) + (1,) * (F.ndim - 1)
        mu, lam = model.mu_e[cells].reshape(shape), model.lam_e[cells].reshape(shape)
    else:
        mu, lam = model.material.mu, model.material.lam
    if kinematics == "green":
        S = svk_stress(F, mu, lam)
        sigma = cauchy(F, S)
    elif kinematics == "linear":
        H = F - np.eye(3)
        eps = 0.5 * (H + np.swapaxes(H, -1, -2))
        S = 2.0 * mu * eps + lam * np.trace(eps, axis1=-2, axis2=-1)[..., None, None] * np.eye(3)
        sigma = S
    else:
        raise InputError("kinematics", f"kinematics must be 'green' or 'linear', got {kinematics!r}")
    return {"F": F, "pk2": S, "cauchy": sigma, "von_mises": von_mises(sigma), "von_mises_pk2": von_mises(S)}


def cell_average(model: FemModel, values: np.ndarray) -> np.ndarray:
    """Volume average over each element of a quadrature-point field (ne, nq, ...)."""
    w = model.dx / model.dx.sum(axis=1, keepdims=True)
    return np.einsum("eq,eq...->e...", w, values)


def nodal_average(model: FemModel, cell_values: np.ndarray) -> np.ndarray:
    """Mean of cell values over the elements sharing each mesh vertex, shape (n_vertices, ...)."""
    t = model.mesh.t
    flat = cell_values.reshape(cell_values.shape[0], -1)
    sums = np.zeros((model.mesh.nvertices, flat.shape[1]))
    np.add.at(sums, t.ravel(), np.repeat(flat[None], t.shape[0], axis=0).reshape(-1, flat.shape[1]))
    counts = np.bincount(t.ravel(), minlength=model.mesh.nvertices)
    return (sums / counts[:, None]).reshape((model.mesh.nvertices,) + cell_values.shape[1:])


def vertex_displacement(model: FemModel, u: np.ndarray) -> np.ndarray:
    """Displacement at the mesh vertices (n_vertices, 3)."""
    return u.reshape(-1, 3)[model.basis.nodal_dofs[0]]


def write_vtu(path, model: FemModel, u: np.ndarray, kinematics: str = "green") -> None:
    """Write displacement, cell and nodal PK2/Cauchy/von Mises fields to a .vtu file."""
    from skfem.io.meshio import to_meshio
    import meshio

    st = quadrature_stresses(model, u, kinematics)
    cells = {k: cell_average(model, st[k]) for k in ("pk2", "cauchy", "von_mises", "von_mises_pk2")}
    point_data = {"displacement": vertex_displacement(model, u),
                  "von_mises": nodal_average(model, cells["von_mises"])}
    cell_data = {"pk2": [cells["pk2"].reshape(-1, 9)], "cauchy": [cells["cauchy"].reshape(-1, 9)],
                 "von_mises": [cells["von_mises"]], "von_mises_pk2": [cells["von_mises_pk2"]]}
    mesh = to_meshio(model.mesh, point_data=point_data, cell_data=cell_data, encode_cell_data=False)
    meshio.write(str(path), mesh)
