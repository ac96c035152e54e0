"""Particles on a regular lattice filling a body (a box or a union of boxes), and their
selection by regions.

Particle ``i`` sits at the centre of its ``l0``-cell, so a box ``Lx x Ly x Lz`` holds
``(Lx/l0) (Ly/l0) (Lz/l0)`` particles, each of volume ``l0**3``.  A region
(:class:`continuum.regions.Region`) selects the particles whose centres lie inside it:
the slab ``[0, k l0]`` holds the first ``k`` particle layers, a slab of material ``k l0``
thick, which is how the FEM side reads the same box.

A :class:`Lattice` also keeps each particle's integer cell coordinates and the map from
cell coordinates to particle index (-1 where a cell holds no particle), which the
assembled tangent and the lattice preconditioners use instead of assuming an ordering.
"""
import math
from typing import NamedTuple

import numpy as np

from continuum.body import Body
from continuum.errors import InputError
from continuum.regions import Region


class Lattice(NamedTuple):
    """Particle centres ``X`` (n, 3), cell coordinates ``ijk`` (n, 3) in the bounding box of
    ``shape`` cells, and ``index[i, j, k]`` -> particle (or -1)."""

    X: np.ndarray
    ijk: np.ndarray
    shape: tuple
    index: np.ndarray


def cells_along(length: float, l0: float, what: str) -> int:
    """Number of l0-cells along an edge; the edge must be a whole multiple of l0."""
    if not (l0 > 0 and math.isfinite(l0)):
        raise InputError("l0", f"particle spacing must be positive, got {l0!r}")
    n = round(length / l0)
    if n < 1 or abs(n * l0 - length) > 1e-9 * max(length, l0):
        raise InputError(what, f"length {float(length):.9g} m is not a whole multiple of l0 = {float(l0):.9g} m")
    return n


def box_lattice(size, l0: float) -> Lattice:
    """Particle centres filling the box ``[0, size]``, numbered x-fastest
    (index = ix + nx (iy + ny iz)), so lattice neighbours are close in memory."""
    shape = tuple(cells_along(s, l0, f"size[{k}]") for k, s in enumerate(size))
    iz, iy, ix = np.meshgrid(*(np.arange(n) for n in shape[::-1]), indexing="ij")
    ijk = np.column_stack([ix.ravel(), iy.ravel(), iz.ravel()]).astype(np.int64)
    index = np.arange(len(ijk), dtype=np.int64).reshape(shape[::-1]).transpose(2, 1, 0).copy()
    return Lattice((ijk + 0.5) * l0, ijk, shape, index)


def body_lattice(body: Body, l0: float) -> Lattice:
    """Particle centres filling ``body``: the cells of the bounding-box lattice (origin at the
    body's lower corner) whose centres lie in the body, numbered x-fastest.  Every box and hole
    bound must lie a whole number of cells from the origin."""
    origin = body.lo
    if not body.is_box:
        for axis in range(3):
            for v in body.breakpoints(axis):
                if v != origin[axis]:
                    cells_along(v - origin[axis], l0, f"box bound {v:.9g} m on axis {'xyz'[axis]}")
    full = box_lattice(body.size, l0)
    X = full.X + origin
    keep = body.contains(X) if not body.is_box else np.ones(len(X), dtype=bool)
    if not keep.any():
        raise InputError("body", "the body holds no particle centre at this spacing")
    index = np.full(full.index.shape, -1, dtype=np.int64)
    ijk = full.ijk[keep]
    index[ijk[:, 0], ijk[:, 1], ijk[:, 2]] = np.arange(len(ijk))
    return Lattice(X[keep], ijk, full.shape, index)


def select(X: np.ndarray, region: Region, l0: float) -> np.ndarray:
    """Indices of particles whose centres lie in ``region`` (tolerance 1e-6 l0 for round-off)."""
    return np.flatnonzero(region.contains(X, tol=1e-6 * l0))
