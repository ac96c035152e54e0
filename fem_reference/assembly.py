"""Element-level einsum assembly of linear and St. Venant–Kirchhoff operators.

Generic scikit-fem forms evaluate every basis pair through Python-level form calls; here
the element matrices of all elements are built at once with NumPy ``einsum`` over the
quadrature points (reference-notes: 5-8x faster) and scattered into a CSR matrix through
a precomputed pattern.  Elements are processed in chunks to bound memory.

Notation: ``G[e, q, a, J]`` reference gradient of scalar basis function a, ``dx[e, q]``
quadrature weight times Jacobian; vector dof (a, i) is component i of basis function a.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from continuum.material import green_lagrange, svk_pk2

CHUNK_ENTRIES = 300_000
"""Element-matrix entries per chunk (about 2.4 MB of float64 per temporary): small enough
to be reused from the allocator instead of freshly page-faulted (0.46 -> 0.28 s for the
SVK tangent of 1,200 Hex2 elements; 4M entries was slower)."""


class Scatter:
    """Sparsity pattern of the global matrix and the map from element entries to CSR data."""

    def __init__(self, edofs: np.ndarray, n: int):
        ne, m = edofs.shape
        rows = np.repeat(edofs, m, axis=1).ravel()
        cols = np.tile(edofs, (1, m)).ravel()
        key = rows.astype(np.int64) * n + cols
        uniq, self.inverse = np.unique(key, return_inverse=True)
        self.indices = (uniq % n).astype(np.int32)
        counts = np.bincount((uniq // n).astype(np.int64), minlength=n)
        self.indptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int32)
        self.n = n
        self.nnz = uniq.size

    def matrix(self, element_matrices: np.ndarray) -> sp.csr_matrix:
        """Sum element matrices (ne, m, m) into a CSR matrix."""
        data = np.bincount(self.inverse, weights=element_matrices.ravel(), minlength=self.nnz)
        return sp.csr_matrix((data, self.indices, self.indptr), shape=(self.n, self.n))


def _chunks(ne: int, m: int):
    step = max(1, CHUNK_ENTRIES // (m * m))
    for s in range(0, ne, step):
        yield slice(s, min(ne, s + step))


def linear_element_matrices(G: np.ndarray, dx: np.ndarray, mu: float, lam: float) -> np.ndarray:
    """Small-strain isotropic stiffness of every element, shape (ne, 3 nbf, 3 nbf)."""
    ne, nq, nbf, _ = G.shape
    out = np.empty((ne, 3 * nbf, 3 * nbf))
    eye = np.eye(3)
    for s in _chunks(ne, 3 * nbf):
        g, w = G[s], dx[s]
        gw = g * w[:, :, None, None]
        t1 = np.einsum("eqai,eqbk->eaibk", gw, g, optimize=True)
        gg = np.einsum("eqaj,eqbj->eab", gw, g, optimize=True)
        k = lam * t1 + mu * t1.transpose(0, 1, 4, 3, 2)
        k += mu * gg[:, :, None, :, None] * eye[None, None, :, None, :]
        out[s] = k.reshape(-1, 3 * nbf, 3 * nbf)
    return out


def deformation_gradient(G: np.ndarray, ue: np.ndarray) -> np.ndarray:
    """F = I + grad u at all quadrature points, shape (ne, nq, 3, 3); ``ue`` is (ne, nbf, 3)."""
    return np.eye(3) + np.einsum("eai,eqaj->eqij", ue, G, optimize=True)


def svk_stress(F: np.ndarray, mu: float, lam: float) -> np.ndarray:
    """Second Piola–Kirchhoff stress of the SVK law (eq. 7) at deformation gradients F."""
    return svk_pk2(green_lagrange(F - np.eye(3)), mu, lam)


def svk_element_forces(G, dx, ue, mu, lam) -> np.ndarray:
    """Internal nodal forces r[e, a, i] = sum_q P_iJ G_aJ dx of every element."""
    F = deformation_gradient(G, ue)
    P = F @ svk_stress(F, mu, lam)
    return np.einsum("eqiJ,eqaJ,eq->eai", P, G, dx, optimize=True)


def svk_element_tangents(G, dx, ue, mu, lam) -> np.ndarray:
    """Consistent tangent dr/du of every element, shape (ne, 3 nbf, 3 nbf).

    K_(ai)(bk) = sum_q dx [ lam A_ai A_bk + mu A_bi A_ak + mu (F F^T)_ik g_a.g_b
                            + delta_ik g_a.S.g_b ],  with A_ai = F_iJ G_aJ.
    """
    ne, nq, nbf, _ = G.shape
    out = np.empty((ne, 3 * nbf, 3 * nbf))
    eye = np.eye(3)
    for s in _chunks(ne, 3 * nbf):
        g, w = G[s], dx[s]
        m = g.shape[0]
        F = deformation_gradient(g, ue[s])
        S = svk_stress(F, mu, lam)
        A = np.einsum("eqiJ,eqaJ->eqai", F, g, optimize=True).reshape(m, nq, 3 * nbf)
        Aw = A * w[:, :, None]
        # the q-sums as batched matrix products (BLAS), not einsum loops
        t1 = np.matmul(Aw.transpose(0, 2, 1), A).reshape(m, nbf, 3, nbf, 3)
        k = lam * t1 + mu * t1.transpose(0, 1, 4, 3, 2)
        FFt = (np.einsum("eqiK,eqkK->eqik", F, F) * w[:, :, None, None]).reshape(m, nq, 9)
        gg = np.matmul(g, g.transpose(0, 1, 3, 2)).reshape(m, nq, nbf * nbf)
        ffgg = np.matmul(FFt.transpose(0, 2, 1), gg).reshape(m, 3, 3, nbf, nbf)
        k += mu * ffgg.transpose(0, 3, 1, 4, 2)
        sg = np.matmul(g, S * w[:, :, None, None])  # (e, q, a, L)
        gsg = np.matmul(sg.transpose(0, 2, 1, 3).reshape(m, nbf, nq * 3),
                        g.transpose(0, 1, 3, 2).reshape(m, nq * 3, nbf))
        k += gsg[:, :, None, :, None] * eye[None, None, :, None, :]
        out[s] = k.reshape(-1, 3 * nbf, 3 * nbf)
    return out
