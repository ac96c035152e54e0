"""A :class:`~continuum.scene.Scene` run by the FEM reference (scikit-fem hexahedra).

Supports, loads and read-outs map onto nodes, elements and facets by the rules of
:mod:`continuum.scene`; stress read-outs are the volume average of the Cauchy stress
over the elements of the read-out region.  A scene's ``fem_supports`` (if any) are
added: they remove rigid-body modes that a dynamic particle run never excites, and are
exact by symmetry (see the scene's docstring).  Linear scenes use the linear solver,
nonlinear scenes the SVK Newton solver.  A scene on a union of boxes (``scene.body``) is
meshed by :func:`fem_reference.mesh.body_mesh` (a material per box).  :func:`reference` is the one mesh-converged
(Richardson) FEM answer of a scene.
"""
import time

import numpy as np

import fem_reference as fem
from continuum.convergence import richardson
from continuum.errors import InputError, NotConvergedError
from continuum.scene import Scene
from fem_reference.mesh import elements_in
from fem_reference.stress import cell_average, quadrature_stresses

# Quadratic Hex2 is the reference element: its GCI on the paper's cantilever is 0.07 %
# at 3-4-6 elements through the depth in 7 s (fem_reference benchmark); Hex1 locks.
REFERENCE_ELEMENT = "hex2"


def build_model(scene: Scene, h: float, element: str = REFERENCE_ELEMENT, refine: int = 1):
    """The FEM model of ``scene`` on the mesh of nominal size ``h / refine``."""
    supports = list(scene.supports) + list(scene.fem_supports)
    loads = list(scene.loads)
    regions = [r.region for r in scene.readouts.values()]
    regions += [r.relative_to for r in scene.readouts.values() if r.relative_to is not None]
    return fem.build_model(scene.size, h, element, supports, loads, scene.material, regions, refine, body=scene.body)


def read(model, scene: Scene, u: np.ndarray) -> dict:
    """All read-outs of the scene for the FEM displacement vector ``u``."""
    values, cells = {}, None
    for name, r in scene.readouts.items():
        if r.quantity == "displacement":
            v = fem.region_mean(model, u, r.region, r.axis)
            if r.relative_to is not None:
                v -= fem.region_mean(model, u, r.relative_to, r.axis)
            values[name] = r.scale * v
        else:
            kin = "green" if scene.nonlinear else "linear"
            cells = cell_average(model, quadrature_stresses(model, u, kin)["cauchy"]) if cells is None else cells
            el = elements_in(model.mesh, r.region, f"read-out {name}")
            vol = model.dx[el].sum(axis=1)
            values[name] = float(np.dot(vol, cells[el, r.component[0], r.component[1]]) / vol.sum())
    return values


def solve(scene: Scene, h: float, element: str = REFERENCE_ELEMENT, refine: int = 1):
    """Read-outs and statistics (dofs, wall time) of one FEM solve of ``scene``."""
    t0 = time.perf_counter()
    model = build_model(scene, h, element, refine)
    if scene.nonlinear:
        u = fem.solve_svk(model).u
    else:
        u = fem.solve_linear(model).u
    return read(model, scene, u), {"n_dof": model.n_dof, "wall_time": time.perf_counter() - t0}


def reference(scene: Scene, h: float, refinements=(1, 2, 3), element: str = REFERENCE_ELEMENT) -> dict:
    """Mesh-converged read-outs: Richardson extrapolation over ``h / refinements``.

    Returns ``{name: {"value", "gci", "order", "fine"}}`` plus ``"_stats"`` (dofs and wall
    time per mesh).  ``h`` must divide every region bound of the scene into whole elements
    only approximately: the mesh inserts node planes at region bounds itself.
    """
    runs = [solve(scene, h, element, r) for r in refinements]
    hs = [h / r for r in refinements]
    out = extrapolate(scene, hs, [v for v, _ in runs])
    out["_stats"] = {"n_dof": [s["n_dof"] for _, s in runs], "wall_time": [s["wall_time"] for _, s in runs],
                     "element": element, "h": hs}
    return out


def extrapolate(scene: Scene, hs, runs) -> dict:
    """``{name: {"value", "gci", "order", "fine"}}`` from the read-outs ``runs`` on meshes ``hs``:
    Richardson over three or more meshes; the finest value and the last change otherwise."""
    out = {}
    for name in scene.readouts:
        vals = [v[name] for v in runs]
        try:
            if len(vals) < 3:
                raise InputError("refinements", "Richardson needs three meshes")
            fit = richardson(hs, vals)
            out[name] = {"value": fit.value, "gci": fit.gci_fine, "order": fit.order, "fine": vals[-1]}
        except (InputError, NotConvergedError):  # exact on every mesh (e.g. a resultant stress): no order
            change = abs(vals[-1] - vals[-2]) / abs(vals[-1]) if len(vals) > 1 else float("nan")
            out[name] = {"value": vals[-1], "gci": change, "order": float("nan"), "fine": vals[-1]}
    return out
