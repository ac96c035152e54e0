"""Particles on a regular lattice filling a box body, and regions of them.

Particle ``i`` sits at the centre of its ``l0``-cell, so a box ``Lx x Ly x Lz`` holds
``(Lx/l0) (Ly/l0) (Lz/l0)`` particles, each of volume ``l0**3``.  A *region* is an
axis-aligned box in reference coordinates; it selects the particles whose centres lie
inside it.  A slab ``[0, k l0]`` therefore selects the first ``k`` particle layers,
i.e. a slab of material ``k l0`` thick, which is how the FEM side reads the same box.
"""
import math
from typing import NamedTuple

import numpy as np

from .errors import InputError


class Region(NamedTuple):
    """Axis-aligned box ``lo <= x <= hi`` in reference coordinates (use +-inf for open sides).

    The one region type of the project: the FEM reference selects nodes and elements
    with the same boxes.
    """

    lo: tuple
    hi: tuple

    def contains(self, points: np.ndarray, tol: float = 0.0) -> np.ndarray:
        """Boolean mask of the rows of ``points`` (n x 3) inside the box, widened by ``tol``."""
        lo = np.asarray(self.lo, dtype=float)
        hi = np.asarray(self.hi, dtype=float)
        return np.all((points >= lo - tol) & (points <= hi + tol), axis=1)

    def describe(self) -> str:
        return f"box {tuple(self.lo)}..{tuple(self.hi)}"


def slab(axis: int, lo: float, hi: float) -> Region:
    """Region of all points with ``lo <= x[axis] <= hi``."""
    a = [-math.inf] * 3
    b = [math.inf] * 3
    a[axis], b[axis] = lo, hi
    return Region(tuple(a), tuple(b))


def cells_along(length: float, l0: float, what: str) -> int:
    """Number of l0-cells along an edge; the edge must be a whole multiple of l0."""
    if not (l0 > 0 and math.isfinite(l0)):
        raise InputError("l0", f"particle spacing must be positive, got {l0!r}")
    n = round(length / l0)
    if n < 1 or abs(n * l0 - length) > 1e-9 * max(length, l0):
        raise InputError(what, f"body edge {length!r} m is not a whole multiple of l0 = {l0!r} m")
    return n


def box_lattice(size, l0: float):
    """Particle centres filling the box ``[0, size]``; returns (positions (n, 3), shape (nx, ny, nz)).

    Ordering is x-fastest (index = ix + nx (iy + ny iz)), so lattice neighbours are
    close in memory.
    """
    shape = tuple(cells_along(s, l0, f"size[{k}]") for k, s in enumerate(size))
    axes = [(np.arange(n) + 0.5) * l0 for n in shape]
    z, y, x = np.meshgrid(axes[2], axes[1], axes[0], indexing="ij")
    X = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    return X, shape


def select(X: np.ndarray, region: Region, l0: float) -> np.ndarray:
    """Indices of particles whose centres lie in ``region`` (tolerance 1e-6 l0 for round-off)."""
    return np.flatnonzero(region.contains(X, tol=1e-6 * l0))
