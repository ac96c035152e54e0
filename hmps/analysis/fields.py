"""Stress recovery per particle and particle fields written to ``.vtu`` (meshio).

PK2 ``S`` (eq. 7, each particle with its own material's constants), Cauchy
``sigma = F S F^T / det F`` and the von Mises stress of the Cauchy stress (the law of
:mod:`continuum.material`).  Computed only when asked for.
"""
import os
import tempfile

import meshio
import numpy as np

from continuum.material import cauchy, green_lagrange, svk_pk2, von_mises

from ..kernels.evaluate import displacement_gradients
from ..setup.model import ParticleModel


def stresses(model: ParticleModel, u: np.ndarray) -> dict:
    """Per-particle PK2, Cauchy (n, 3, 3), von Mises (n,) stress and det F of displacement ``u``."""
    H = displacement_gradients(model, u)
    F = H + np.eye(3)
    mu = model.material_values("mu")[:, None, None]
    lam = model.material_values("lam")[:, None, None]
    S = svk_pk2(green_lagrange(H), mu, lam)
    sigma = cauchy(F, S)
    return {"pk2": S, "cauchy": sigma, "von_mises": von_mises(sigma), "det_F": np.linalg.det(F)}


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
