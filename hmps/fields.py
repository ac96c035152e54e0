"""Stress recovery per particle and particle fields written to ``.vtu`` (meshio).

PK2 ``S`` (eq. 7), first PK ``P = F S``, Cauchy ``sigma = F S F^T / det F`` and the von
Mises stress of the Cauchy stress.  Computed only when a run asks for them.
"""
import os
import tempfile

import meshio
import numpy as np

from .integrator import displacement_gradients
from .model import ParticleModel


def stresses(model: ParticleModel, u: np.ndarray) -> dict:
    """Per-particle PK2, Cauchy (n, 3, 3) and von Mises (n,) stress of displacement ``u``."""
    m = model.material
    H = displacement_gradients(model, u)
    F = H + np.eye(3)
    E = 0.5 * (H + np.swapaxes(H, 1, 2) + np.einsum("nki,nkj->nij", H, H))
    S = 2 * m.mu * E + m.lam * np.trace(E, axis1=1, axis2=2)[:, None, None] * np.eye(3)
    J = np.linalg.det(F)
    sigma = np.einsum("nik,nkl,njl->nij", F, S, F) / J[:, None, None]
    return {"pk2": S, "cauchy": sigma, "von_mises": von_mises(sigma), "det_F": J}


def von_mises(sigma: np.ndarray) -> np.ndarray:
    """sqrt(3/2 s:s) with the deviator s of each stress tensor in ``sigma`` (n, 3, 3)."""
    dev = sigma - np.trace(sigma, axis1=1, axis2=2)[:, None, None] * np.eye(3) / 3
    return np.sqrt(1.5 * np.einsum("nij,nij->n", dev, dev))


def write_vtu(path, model: ParticleModel, u: np.ndarray, deformed: bool = False, **extra):
    """Write particles with displacement, stresses and ``extra`` point fields to ``path``.

    The file is written to a temporary name and renamed, so no half-written file is left.
    """
    s = stresses(model, u)
    sym = lambda T: T[:, [0, 1, 2, 0, 1, 0], [0, 1, 2, 1, 2, 2]]  # xx yy zz xy yz xz
    data = {"displacement": u, "von_mises": s["von_mises"], "cauchy": sym(s["cauchy"]),
            "pk2": sym(s["pk2"]), "det_F": s["det_F"], **extra}
    points = model.X0 + u if deformed else model.X0
    mesh = meshio.Mesh(points, [("vertex", np.arange(model.n)[:, None])], point_data=data)
    path = os.fspath(path)
    fd, tmp = tempfile.mkstemp(suffix=".vtu", dir=os.path.dirname(path) or ".")
    os.close(fd)
    try:
        meshio.write(tmp, mesh)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
