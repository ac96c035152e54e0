"""Read-outs: averages of a displacement component over a region, and point probes.

``region_mean`` is a *consistent integral average*: ``int u_c dV / V`` over the
elements of a volume region (e.g. the last particle layer, a slab of thickness l0), or
``int u_c dA / A`` over the facets of a plane region.  It converges with the mesh, unlike
a plain nodal mean (``node_average``, given for comparison), which depends on how the
nodes are distributed.
"""
from __future__ import annotations

import numpy as np

from continuum.errors import InputError

from .mesh import REL_TOL, elements_in, facets_in, points_in
from .model import FemModel, face_weights, volume_weights
from continuum.regions import as_region, flat_axes


def _component(component) -> int:
    if component not in (0, 1, 2):
        raise InputError("component", f"displacement component must be 0, 1 or 2, got {component!r}")
    return int(component)


def region_weights(model: FemModel, region) -> np.ndarray:
    """Normalised consistent weights (sum 1) of the scalar dofs for averaging over ``region``."""
    region = as_region(region, "readout")
    n_flat = len(flat_axes(region))
    if n_flat == 0:
        w = volume_weights(model.mesh, model.element, elements_in(model.mesh, region, "readout"))
    elif n_flat == 1:
        w = face_weights(model.mesh, model.element, facets_in(model.mesh, region, "readout"))
    else:
        raise InputError("readout", f"use probe() for lines and points, got {region}")
    return w / w.sum()


def region_mean(model: FemModel, u: np.ndarray, region, component: int) -> float:
    """Integral average of displacement ``component`` over a volume or plane region."""
    return float(region_weights(model, region) @ u[_component(component)::3])


def node_average(model: FemModel, u: np.ndarray, region, component: int) -> float:
    """Plain mean of displacement ``component`` over the mesh vertices inside ``region``."""
    region = as_region(region, "readout")
    verts = np.flatnonzero(points_in(model.mesh.p, region, REL_TOL * float(np.max(model.size))))
    if verts.size == 0:
        raise InputError("readout", f"no mesh vertex lies in {region}")
    return float(np.mean(u[3 * model.basis.nodal_dofs[0, verts] + _component(component)]))


def probe(model: FemModel, u: np.ndarray, points) -> np.ndarray:
    """Displacement (n, 3) interpolated at reference points (n, 3) inside the body."""
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    if pts.shape[1] != 3 or np.any(pts < -1e-12) or np.any(pts > model.size + 1e-12):
        raise InputError("points", f"probe points must be (n, 3) inside the body, got shape {pts.shape}")
    P = model.basis.probes(pts.T)
    return np.stack([P @ u[c::3] for c in range(3)], axis=1)
