"""Fixed (total-Lagrangian) neighbourhoods, weights and shape matrices.

* Neighbours are all particles within ``re`` of particle ``i`` in the reference
  configuration (``0 < |r0_ij| < re``), found once with scipy's cKDTree and stored CSR
  (``ptr``, ``nbr``), each row sorted by neighbour index.
* Weight, eq. (4): ``w = re/r - 1`` (``"eq4"``, the paper's), or ``w = re**2/r**2 - 1``
  (``"inverse_square"``, used elsewhere in the HMPS literature).
* Shape matrix, eq. (6): ``A_i = sum_j w_ij r0_ij (x) r0_ij``; its inverse is stored.
* MPS Laplacian constants of eq. (12), ``n0 = sum_j w_ij`` and
  ``lambda_L = sum_j |r0_ij|^2 w_ij / n0``, taken for a full interior neighbourhood.
"""
import itertools

import numpy as np
from scipy.spatial import cKDTree

from continuum.errors import InputError

from .weights import weight

# Largest accepted condition number of a normalised shape matrix A_i.  The worst
# particle of a box (a corner) at re = 2.0 l0 has cond(A) ~ 4 (measured), a particle
# of a one-layer-thick body has cond = inf.  1e3 leaves ample room for legitimate
# bodies and still refuses a near-degenerate fit.
MAX_SHAPE_CONDITION = 1e3

CHUNK = 1 << 16
"""Particles per chunk of the set-up's bond arithmetic: ~0.3 GB of transients at 32 neighbours
(~5 KB a particle), a fixed cost instead of one that grows with the model (the 4.1M-particle
cantilever's bonds at once would need ~20 GB)."""


def _chunks(n, chunk):
    """``(a, b)`` ranges of ``chunk`` consecutive particles covering ``[0, n)``."""
    for a in range(0, n, chunk):
        yield a, min(n, a + chunk)


def neighbour_lists(X: np.ndarray, re: float, chunk: int = CHUNK):
    """CSR neighbour lists of all pairs with ``0 < |X_j - X_i| < re``: (ptr int64, nbr int32),
    each row sorted by neighbour index.  Queried ``chunk`` particles at a time, so the
    transient memory is that of one chunk's rows, not of all pairs."""
    n = len(X)
    tree = cKDTree(X)
    r = re * (1.0 - 1e-12)
    counts = np.zeros(n, dtype=np.int64)
    parts = []
    for a, b in _chunks(n, chunk):
        rows = tree.query_ball_point(X[a:b], r, return_sorted=True)
        cnt = np.fromiter(map(len, rows), np.int64, b - a)
        flat = np.fromiter(itertools.chain.from_iterable(rows), np.int64, int(cnt.sum()))
        own = flat == np.repeat(np.arange(a, b), cnt)  # the particle itself (distance 0)
        counts[a:b] = cnt - 1
        parts.append(flat[~own].astype(np.int32))
    ptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(counts, out=ptr[1:])
    nbr = np.concatenate(parts) if parts else np.zeros(0, np.int32)
    return ptr, nbr


def _bond_vectors(X, ptr, nbr, a, b):
    """``(local rows, r0)`` of the bonds of particles ``a .. b-1`` (rows counted from a)."""
    k0, k1 = ptr[a], ptr[b]
    rows = np.repeat(np.arange(b - a), np.diff(ptr[a:b + 1]))
    return rows, X[nbr[k0:k1]] - X[a + rows]


def bond_weights(X, ptr, nbr, re: float, kind: str = "eq4", chunk: int = CHUNK) -> np.ndarray:
    """Weight of every bond (CSR order), eq. (4) or the kind named, ``chunk`` particles at a time."""
    w = np.empty(len(nbr))
    for a, b in _chunks(len(X), chunk):
        _, r0 = _bond_vectors(X, ptr, nbr, a, b)
        w[ptr[a]:ptr[b]] = weight(np.linalg.norm(r0, axis=1), re, kind)
    return w


def shape_matrices(X, ptr, nbr, w, chunk: int = CHUNK):
    """Shape matrices ``A_i`` (eq. 6), shape (n, 3, 3); each row's bonds summed in CSR order,
    ``chunk`` particles at a time."""
    A = np.zeros((len(X), 3, 3))
    for a, b in _chunks(len(X), chunk):
        rows, r0 = _bond_vectors(X, ptr, nbr, a, b)
        wr0 = w[ptr[a]:ptr[b], None] * r0
        np.add.at(A[a:b], rows, wr0[:, :, None] * r0[:, None, :])
    return A


def checked_inverse(A: np.ndarray, re_factor: float) -> np.ndarray:
    """Inverse of every shape matrix; raises InputError if any is singular or ill-conditioned."""
    eig = np.linalg.eigvalsh(A)
    with np.errstate(divide="ignore", invalid="ignore"):
        cond = np.where(eig[:, 0] > 0, eig[:, 2] / eig[:, 0], np.inf)
    worst = int(np.argmax(cond))
    if not cond[worst] <= MAX_SHAPE_CONDITION:
        raise InputError(
            "re",
            f"shape matrix A_i of particle {worst} is singular or ill-conditioned "
            f"(cond = {cond[worst]:.3g} > {MAX_SHAPE_CONDITION:g}) at re = {re_factor:g} l0: "
            "the influence radius is too small or the body is too thin for a 3-D "
            "least-squares deformation gradient",
        )
    return np.linalg.inv(A)


def interior_constants(l0: float, re: float, kind: str = "eq4"):
    """MPS constants ``(n0, lambda_L)`` of a full interior lattice neighbourhood (eq. 12)."""
    k = int(np.ceil(re / l0))
    g = np.arange(-k, k + 1) * l0
    off = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    r = np.linalg.norm(off, axis=1)
    r = r[(r > 0) & (r < re)]
    w = weight(r, re, kind)
    n0 = w.sum()
    return n0, float((r ** 2 * w).sum() / n0)
