"""Element-level assembly of linear and St. Venant–Kirchhoff operators, and their sparsity patterns.

This module owns (1) the element matrices and forces, built for all elements at once with
NumPy batched products over the quadrature points (reference-notes: 5-8x faster than
scikit-fem's Python-level forms) and Numba passes for the point-wise terms, in chunks of
elements to bound memory, and (2) the two ways of summing element matrices into a global
sparse matrix:

* :class:`Scatter`: the full matrix over all dofs (CSR), for the public ``stiffness`` /
  ``tangent`` operators, the modal analysis and the tests;
* :class:`ReducedPattern`: what the solvers factorize: the upper block triangle (3x3
  node blocks) of the free part, in the fill-reducing node order of the direct solver,
  with one precomputed gather map from the element node pairs to their blocks.  A Newton
  iteration then composes the element matrices from their parts (:func:`svk_tangent_parts`,
  :func:`linear_element_parts`) and adds their local upper triangles straight into the
  factorization's data in one pass, chunk by chunk (no (ne, m, m) array, no
  ``K[free][:, free]`` or ``A[p][:, p]`` copies of the ~10M-entry matrix, no ordering
  recomputed).  Measured, 2-core machine shared with other jobs (CPU times, one thread):
  HexS2 cantilever, 4,096 elements, 58,752 free dofs, the former route spent 5-6 s in the
  ``np.unique`` of ``Scatter`` on first use, 0.65 s in the element matrices and 0.8 s in
  ``K[free][:, free]`` and ``A[p][:, p]``; the pattern is built in ~0.1 s once per model
  and the stiffness gathered in ~0.1 s (one element class, :func:`element_classes`).  SVK
  tangent of the 1,908 HexS2 elements of the finest Fig. 5 elastica mesh: 0.30 s (former
  einsum tangent, ``Scatter``, ``K[free][:, free]``) -> 0.086 s.

Material parameters ``mu``, ``lam`` of :func:`linear_element_matrices`,
:func:`svk_element_forces` and :func:`svk_element_tangents` (and of the chunk / parts
functions behind them) are scalars or per-element arrays of shape (n_elements,) (a body of
several materials; the scalar path is unchanged, bit for bit).  The :class:`ReducedPattern`
gather of parts takes scalars only (single-material models).

Notation: ``G[e, q, a, J]`` reference gradient of scalar basis function a, ``dx[e, q]``
quadrature weight times Jacobian; vector dof (a, i) is component i of basis function a.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numba import njit

from continuum.errors import InputError
from continuum.material import green_lagrange, svk_pk2

CHUNK_ENTRIES = 300_000
"""Element-matrix entries per chunk (about 2.4 MB of float64 per temporary): small enough
to be reused from the allocator instead of freshly page-faulted (0.46 -> 0.28 s for the
SVK tangent of 1,200 Hex2 elements; 4M entries was slower)."""


class Scatter:
    """Sparsity pattern of the global matrix (all dofs) and the map from element entries to CSR data."""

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


# --------------------------------------------------------------------------- reduced pattern

@njit(cache=True)
def _node_graph(sd, n_nodes):
    """Node adjacency (CSR, sorted, self included) of the scalar element dofs ``sd`` (ne, nbf)."""
    ne, nbf = sd.shape
    # node -> elements
    cnt = np.zeros(n_nodes + 1, np.int64)
    for e in range(ne):
        for a in range(nbf):
            cnt[sd[e, a] + 1] += 1
    for i in range(n_nodes):
        cnt[i + 1] += cnt[i]
    fill = cnt[:-1].copy()
    elems = np.empty(cnt[-1], np.int64)
    for e in range(ne):
        for a in range(nbf):
            s = sd[e, a]
            elems[fill[s]] = e
            fill[s] += 1
    mark = np.full(n_nodes, -1, np.int64)
    ptr = np.zeros(n_nodes + 1, np.int64)
    for s in range(n_nodes):  # pass 1: degrees
        d = 0
        for j in range(cnt[s], cnt[s + 1]):
            e = elems[j]
            for b in range(nbf):
                t = sd[e, b]
                if mark[t] != s:
                    mark[t] = s
                    d += 1
        ptr[s + 1] = ptr[s] + d
    adj = np.empty(ptr[-1], np.int64)
    mark[:] = -1
    for s in range(n_nodes):  # pass 2: neighbours
        k = ptr[s]
        for j in range(cnt[s], cnt[s + 1]):
            e = elems[j]
            for b in range(nbf):
                t = sd[e, b]
                if mark[t] != s:
                    mark[t] = s
                    adj[k] = t
                    k += 1
        adj[ptr[s]:ptr[s + 1]] = np.sort(adj[ptr[s]:ptr[s + 1]])
    return ptr, adj


@njit(cache=True)
def _upper_blocks(ptr, adj, npos, nb):
    """Upper block pattern (block row P <= block column Q, sorted; diagonal first) of the reduced
    nodes numbered by ``npos`` (-1: node without a free dof)."""
    n_nodes = ptr.size - 1
    counts = np.zeros(nb + 1, np.int64)
    for s in range(n_nodes):
        P = npos[s]
        if P < 0:
            continue
        c = 0
        for j in range(ptr[s], ptr[s + 1]):
            if npos[adj[j]] >= P:
                c += 1
        counts[P + 1] = c
    for P in range(nb):
        counts[P + 1] += counts[P]
    indices = np.empty(counts[-1], np.int32)
    for s in range(n_nodes):
        P = npos[s]
        if P < 0:
            continue
        k = counts[P]
        for j in range(ptr[s], ptr[s + 1]):
            Q = npos[adj[j]]
            if Q >= P:
                indices[k] = Q
                k += 1
        indices[counts[P]:counts[P + 1]] = np.sort(indices[counts[P]:counts[P + 1]])
    return counts.astype(np.int32), indices


@njit(cache=True)
def _find_block(indptr, indices, P, Q):
    lo, hi = indptr[P], indptr[P + 1] - 1
    while lo < hi:
        mid = (lo + hi) // 2
        if indices[mid] < Q:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(cache=True)
def _pair_map(sd, npos, indptr, indices):
    """Per element and local node pair (a <= b, row-major): the data offset of its 3x3 block
    (-1 if a node has no free dof) and whether the block is stored transposed (block row of
    node b before that of node a)."""
    ne, nbf = sd.shape
    npair = nbf * (nbf + 1) // 2
    base = np.full((ne, npair), -1, np.int32)
    swap = np.zeros((ne, npair), np.bool_)
    for e in range(ne):
        p = 0
        for a in range(nbf):
            P = npos[sd[e, a]]
            for b in range(a, nbf):
                Q = npos[sd[e, b]]
                if P >= 0 and Q >= 0:
                    if P <= Q:
                        base[e, p] = 9 * _find_block(indptr, indices, P, Q)
                    else:
                        base[e, p] = 9 * _find_block(indptr, indices, Q, P)
                        swap[e, p] = True
                p += 1
    return base, swap


@njit(cache=True, inline="always")
def _add_block(data, bs, sw, diag, v, fa, fb):
    """data[block] += v (3x3, rows masked by ``fa``, columns by ``fb``); transposed if ``sw``;
    only the upper half of a diagonal block (mirrored by :func:`_finish_blocks`)."""
    for i in range(3):
        if not fa[i]:
            continue
        for k in range(i if diag else 0, 3):
            if fb[k]:
                if sw:
                    data[bs + 3 * k + i] += v[i, k]
                else:
                    data[bs + 3 * i + k] += v[i, k]


@njit(cache=True)
def _scatter_full(base, swap, efree, ke, data):
    """Add the local upper triangle of full element matrices ``ke`` (n_s, m, m) into block data."""
    ne = ke.shape[0]
    nbf = ke.shape[1] // 3
    v = np.empty((3, 3))
    for e in range(ne):
        p = -1
        for a in range(nbf):
            fa = efree[e, 3 * a:3 * a + 3]
            for b in range(a, nbf):
                p += 1
                bs = base[e, p]
                if bs < 0:
                    continue
                for i in range(3):
                    for k in range(3):
                        v[i, k] = ke[e, 3 * a + i, 3 * b + k]
                _add_block(data, bs, swap[e, p], a == b, v, fa, efree[e, 3 * b:3 * b + 3])


_SYM6 = np.array([[0, 1, 2], [1, 3, 4], [2, 4, 5]])
"""Index of the symmetric 3x3 entry (i, k) in the 6-vector (00, 01, 02, 11, 12, 22)."""


@njit(cache=True)
def _scatter_parts(base, swap, efree, t1, X6, D, lam, mu, data, has_x):
    """Compose and gather element matrices given in parts (see :func:`_compose`) in one pass,
    block by block: v_ik = lam T_ik + mu T_ki + mu X_ik + delta_ik D_ab with T the (a, b)
    3x3 block of t1 and X the pair's symmetric 6-vector of X6."""
    ne = t1.shape[0]
    nbf = D.shape[1]
    v = np.empty((3, 3))
    for e in range(ne):
        p = -1
        for a in range(nbf):
            fa = efree[e, 3 * a:3 * a + 3]
            for b in range(a, nbf):
                p += 1
                bs = base[e, p]
                if bs < 0:
                    continue
                r, c = 3 * a, 3 * b
                for i in range(3):
                    for k in range(3):
                        v[i, k] = lam * t1[e, r + i, c + k] + mu * t1[e, r + k, c + i]
                if has_x:
                    x0, x1, x2 = mu * X6[e, 0, p], mu * X6[e, 1, p], mu * X6[e, 2, p]
                    x3, x4, x5 = mu * X6[e, 3, p], mu * X6[e, 4, p], mu * X6[e, 5, p]
                    v[0, 0] += x0
                    v[0, 1] += x1
                    v[1, 0] += x1
                    v[0, 2] += x2
                    v[2, 0] += x2
                    v[1, 1] += x3
                    v[1, 2] += x4
                    v[2, 1] += x4
                    v[2, 2] += x5
                d = D[e, a, b]
                v[0, 0] += d
                v[1, 1] += d
                v[2, 2] += d
                _add_block(data, bs, swap[e, p], a == b, v, fa, efree[e, 3 * b:3 * b + 3])


@njit(cache=True)
def _finish_blocks(data, diag_blocks, fixed_slots):
    """Mirror the upper half of every diagonal block into its lower half; put the mean free
    diagonal on the diagonal slots of fixed components of free nodes (decoupled rows)."""
    total, count = 0.0, 0
    for d in diag_blocks:
        for i in range(3):
            for k in range(i + 1, 3):
                data[d + 3 * k + i] = data[d + 3 * i + k]
            v = data[d + 4 * i]
            if v != 0.0:
                total += abs(v)
                count += 1
    scale = total / max(count, 1)
    for f in fixed_slots:
        data[f] = scale


class ReducedPattern:
    """Upper block triangle (3x3 blocks) of the free part of the global matrix, in a given node order.

    Rows are the nodes with at least one free dof (``nb`` of them), numbered ``npos`` in
    the order ``node_order`` (nested dissection, :mod:`.ordering`); reduced dof
    ``3 npos[s] + c`` is component c of node s (``n = 3 nb`` unknowns).  A component that is
    fixed at a node with free components keeps its row as a decoupled equation
    ``d x = 0`` (d: the mean diagonal), so that every node is one 3x3 block: PARDISO's BSR
    input (``iparm[36] = 3``) then analyses the 9x smaller node graph (HexS2 cantilever,
    58,752 dofs: 0.06 s against 0.4-0.5 s for the scalar CSR, same factorization time).

    ``indptr``/``indices`` (int32, zero based, sorted, diagonal block first in every row)
    describe the upper block CSR; data holds row-major 3x3 blocks (diagonal blocks full).
    The gather map is per element and local node pair (a <= b): ``pair_base[e, p]`` the
    data offset of the pair's block (-1 if a node has no free dof), ``pair_swap[e, p]``
    whether it is stored transposed; ``edof_free[e, l]`` marks the free element dofs.
    Only the local upper triangle is gathered (the element matrices are symmetric), block
    by block, so that the 9 entries of a block are written together (HexS2: 210 map
    entries per element instead of 1,830; the gather of the 1,908 HexS2 tangents of the
    finest Fig. 5 elastica mesh 34 -> 17 ms CPU).
    ``rpos[j]`` is the reduced dof of free dof ``free[j]``.
    """

    block = 3

    def __init__(self, edofs: np.ndarray, n_dof: int, free: np.ndarray, node_order: np.ndarray | None = None):
        edofs = np.ascontiguousarray(edofs, dtype=np.int64)
        ne, m = edofs.shape
        n_nodes = n_dof // 3
        self.free = np.asarray(free, dtype=np.int64)
        self.n_free = self.free.size
        self.n_dof = n_dof
        dof_free = np.zeros(n_dof, dtype=np.bool_)
        dof_free[self.free] = True
        node_free = dof_free.reshape(-1, 3).any(axis=1)
        order = np.arange(n_nodes) if node_order is None else np.asarray(node_order, dtype=np.int64)
        order = order[node_free[order]]
        self.nb = order.size
        self.n = 3 * self.nb
        self.npos = np.full(n_nodes, -1, np.int64)
        self.npos[order] = np.arange(self.nb)
        self.pos = np.where(dof_free, 3 * np.repeat(self.npos, 3) + np.tile(np.arange(3), n_nodes), -1)
        self.rpos = self.pos[self.free]
        sd = np.ascontiguousarray(edofs[:, ::3] // 3)
        ptr, adj = _node_graph(sd, n_nodes)
        self.indptr, self.indices = _upper_blocks(ptr, adj, self.npos, self.nb)
        self.nnz = 9 * int(self.indptr[-1])
        self.pair_base, self.pair_swap = _pair_map(sd, self.npos, self.indptr.astype(np.int64), self.indices)
        self.edof_free = dof_free[edofs]
        self.fixed_elements = np.flatnonzero(~self.edof_free.all(axis=1))  # the only ones in K_fp
        self.edofs = edofs
        self.diag_blocks = 9 * self.indptr[:-1].astype(np.int64)  # the diagonal block is the first of a row
        reduced_fixed = np.ones(self.n, dtype=bool)
        reduced_fixed[self.rpos] = False
        rf = np.flatnonzero(reduced_fixed)
        self.fixed_slots = self.diag_blocks[rf // 3] + 4 * (rf % 3)

    def new_data(self) -> np.ndarray:
        """Zeroed data array (nnz)."""
        return np.zeros(self.nnz)

    def add(self, data: np.ndarray, s: slice, ke: np.ndarray) -> None:
        """Add the element matrices ``ke`` (elements ``s``, shape (n_s, m, m)) into ``data``."""
        _scatter_full(self.pair_base[s], self.pair_swap[s], self.edof_free[s], np.ascontiguousarray(ke), data)

    def assemble_parts(self, parts, lam: float, mu: float, coupling: np.ndarray | None = None):
        """As :meth:`assemble`, from element matrices in parts ``(slice, t1, X, D)``
        (:func:`linear_element_parts`, :func:`svk_tangent_parts`), composed and gathered in one
        pass without forming the element matrices (the coupling term forms those it needs).
        Per-element ``lam``, ``mu`` (n_elements,) compose the element matrices chunk by chunk."""
        if np.ndim(lam) or np.ndim(mu):
            ne = self.edofs.shape[0]
            lam, mu = per_element(lam, ne, "lam"), per_element(mu, ne, "mu")
            chunks = ((s, _compose(t1, X, D, _take(lam, s, 0), _take(mu, s, 0))) for s, t1, X, D in parts)
            return self.assemble(chunks, coupling)
        if coupling is not None:
            return self.assemble(((s, _compose(t1, X, D, lam, mu)) for s, t1, X, D in parts), coupling)
        data = self.new_data()
        dummy = np.zeros((1, 1, 1))
        for s, t1, X6, D in parts:
            _scatter_parts(self.pair_base[s], self.pair_swap[s], self.edof_free[s], np.ascontiguousarray(t1),
                           dummy if X6 is None else np.ascontiguousarray(X6), np.ascontiguousarray(D), lam, mu, data,
                           X6 is not None)
        return self.finish(data)

    def finish(self, data: np.ndarray) -> np.ndarray:
        """Complete assembled data: full diagonal blocks, decoupled rows of fixed components."""
        _finish_blocks(data, self.diag_blocks, self.fixed_slots)
        return data

    def assemble(self, chunks, coupling: np.ndarray | None = None):
        """Sum the element-matrix chunks ``(slice, ke)`` into block data (length nnz).

        With ``coupling`` (full prescribed-displacement vector, zero on the free dofs), also
        returns ``K_fp u_p`` on the free dofs in the natural free order (for the right-hand side
        ``f_f - K_fp u_p``), computed at element level from the elements that touch a non-zero
        prescribed value (the full-matrix block K_fp is never formed).
        """
        data = self.new_data()
        if coupling is None:
            for s, ke in chunks:
                self.add(data, s, ke)
            return self.finish(data)
        touch = np.zeros(self.edofs.shape[0], dtype=bool)
        touch[self.fixed_elements] = np.any(coupling[self.edofs[self.fixed_elements]] != 0.0, axis=1)
        ue = np.where(touch[:, None], coupling[self.edofs], 0.0)
        kfp = np.zeros(self.n_dof)
        for s, ke in chunks:
            self.add(data, s, ke)
            t = np.flatnonzero(touch[s])
            if t.size:
                fe = np.einsum("eij,ej->ei", ke[t], ue[s][t])
                np.add.at(kfp, self.edofs[s][t].ravel(), fe.ravel())
        return self.finish(data), kfp[self.free]

    def upper(self, data: np.ndarray) -> sp.bsr_matrix:
        """The upper block triangle as a SciPy BSR matrix (reduced order, shares ``data``)."""
        blocks = data.reshape(-1, 3, 3)
        return sp.bsr_matrix((blocks, self.indices, self.indptr), shape=(self.n, self.n))

    def full(self, data: np.ndarray) -> sp.csr_matrix:
        """The symmetric matrix (both triangles, reduced order, with the decoupled rows), CSR."""
        off = data.copy()
        off.reshape(-1, 9)[self.indptr[:-1]] = 0.0  # strictly upper blocks
        U = self.upper(data).tocsr()
        S = sp.bsr_matrix((off.reshape(-1, 3, 3), self.indices, self.indptr), shape=(self.n, self.n)).tocsr()
        return (U + S.T).tocsr()

    def to_reduced(self, x_free: np.ndarray) -> np.ndarray:
        """A free-dof vector (natural order of ``free``) in the reduced order (zero on decoupled rows)."""
        y = np.zeros(self.n)
        y[self.rpos] = x_free
        return y

    def from_reduced(self, y: np.ndarray) -> np.ndarray:
        """A reduced-order vector back in the natural order of ``free``."""
        return y[self.rpos]


# --------------------------------------------------------------------------- element operators

def per_element(value, ne: int, name: str):
    """``value`` as a float if it is a scalar, else as a float array of shape (ne,)
    (a Lame parameter per element); InputError naming ``name`` otherwise."""
    if np.ndim(value) == 0:
        return float(value)
    v = np.asarray(value, dtype=float)
    if v.shape != (ne,):
        raise InputError(name, f"a per-element {name} needs shape ({ne},), got {v.shape}")
    return v


def _take(value, s: slice, ndim: int):
    """The elements ``s`` of a per-element parameter, shaped to broadcast against arrays of
    ``1 + ndim`` axes (element first); a scalar unchanged."""
    if isinstance(value, float):
        return value
    return value[s].reshape((-1,) + (1,) * ndim)


def _chunks(ne: int, m: int):
    step = max(1, CHUNK_ENTRIES // (m * m))
    for s in range(0, ne, step):
        yield slice(s, min(ne, s + step))


def _collect(ne, m, chunks) -> np.ndarray:
    out = np.empty((ne, m, m))
    for s, k in chunks:
        out[s] = k
    return out


def _pair_index(nbf: int) -> np.ndarray:
    """(nbf, nbf) index of the node pair (min(a, b), max(a, b)) in the row-major pair order."""
    a, b = np.triu_indices(nbf)
    idx = np.empty((nbf, nbf), np.int64)
    idx[a, b] = idx[b, a] = np.arange(a.size)
    return idx


def _compose(t1, X6, D, lam, mu):
    """Element matrices K_(ai)(bk) = lam t1_(ai)(bk) + mu t1_(ak)(bi) + mu X_ikab + delta_ik D_ab
    from the parts (X in its symmetric layout X6[e, sym(i, k), pair(a, b)], or None)."""
    c, nbf = D.shape[0], D.shape[1]
    if np.ndim(lam):  # per-element parameters of these c elements, (c,)
        lam = np.reshape(lam, (c, 1, 1, 1, 1))
    if np.ndim(mu):
        mu = np.reshape(mu, (c, 1, 1, 1, 1))
    t1 = t1.reshape(c, nbf, 3, nbf, 3)
    k = lam * t1 + mu * t1.transpose(0, 1, 4, 3, 2)
    if X6 is not None:
        X = X6[:, _SYM6[:, :, None, None], _pair_index(nbf)[None, None]]  # (c, 3, 3, nbf, nbf)
        k += mu * X.transpose(0, 3, 1, 4, 2)
    k += D[:, :, None, :, None] * np.eye(3)[None, None, :, None, :]
    return k.reshape(c, 3 * nbf, 3 * nbf)


def linear_element_parts(G: np.ndarray, dx: np.ndarray, mu: float, lam: float):
    """Small-strain isotropic stiffness in parts, yielded as ``(slice, t1, None, D)`` (see :func:`_compose`).

    K_(ai)(bk) = sum_q dx [lam g_ai g_bk + mu g_bi g_ak + mu delta_ik g_a.g_b]: t1 the
    first q-sum, D = mu sum_q dx g_a.g_b; the q-sums as batched matrix products (BLAS).
    """
    ne, nq, nbf, _ = G.shape
    mu = per_element(mu, ne, "mu")
    for s in _chunks(ne, 3 * nbf):
        g, w = G[s], dx[s]
        c = g.shape[0]
        A = g.reshape(c, nq, 3 * nbf)
        t1 = np.matmul((A * w[:, :, None]).transpose(0, 2, 1), A)
        D = np.matmul((g * (_take(mu, s, 1) * w)[:, :, None, None]).transpose(0, 2, 1, 3).reshape(c, nbf, nq * 3),
                      g.transpose(0, 1, 3, 2).reshape(c, nq * 3, nbf))
        yield s, t1, None, D


def element_classes(points: np.ndarray, cells: np.ndarray, G: np.ndarray, dx: np.ndarray, rtol: float = 1e-12):
    """Classes of congruent elements: ``(rep, inverse)`` with element e a translate of ``rep[inverse[e]]``.

    The key is the element's vertex offsets from its first vertex (``points`` (3, nv),
    ``cells`` (nv_e, ne)), rounded at ``rtol`` of the largest offset; a class member whose
    quadrature weights or first-point gradients differ from its representative's by more
    than ``rtol`` relative gets a class of its own.  The linear element matrix depends only
    on the class (a structured box mesh has a handful: 1 for the 4,096 elements of the
    HexS2 cantilever, 3 for the 2,088 of the fixed-fixed beam), so it is computed once per class.
    """
    ne = cells.shape[1]
    off = (points[:, cells] - points[:, cells[0]][:, None, :]).transpose(2, 1, 0).reshape(ne, -1)
    key = np.round(off / max(np.abs(off).max(), np.finfo(float).tiny) / rtol)
    _, rep, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    bad = (np.abs(dx - dx[rep[inverse]]).max(axis=1) > rtol * np.abs(dx).max()) | \
          (np.abs(G[:, 0] - G[rep[inverse], 0]).max(axis=(1, 2)) > rtol * np.abs(G).max())
    if np.any(bad):
        lone = np.flatnonzero(bad)
        inverse[lone] = rep.size + np.arange(lone.size)
        rep = np.concatenate([rep, lone])
    return rep, inverse


def linear_class_parts(G: np.ndarray, dx: np.ndarray, mu: float, lam: float, rep: np.ndarray, inverse: np.ndarray):
    """:func:`linear_element_parts` computed once per element class (:func:`element_classes`) and
    yielded in the chunks of all elements (4,096 HexS2 elements: 0.2 s -> 0.01 s)."""
    ne, _, nbf, _ = G.shape
    t1r, Dr = [], []
    for _, t1, _, D in linear_element_parts(G[rep], dx[rep], mu, lam):
        t1r.append(t1)
        Dr.append(D)
    t1r, Dr = np.concatenate(t1r), np.concatenate(Dr)
    for s in _chunks(ne, 3 * nbf):
        yield s, t1r[inverse[s]], None, Dr[inverse[s]]


def linear_element_chunks(G: np.ndarray, dx: np.ndarray, mu: float, lam: float):
    """Small-strain isotropic stiffness, yielded as ``(slice, k)`` with k (n_s, 3 nbf, 3 nbf)
    (0.65 -> 0.37 s for 4,096 HexS2 elements against the former einsum)."""
    ne = G.shape[0]
    mu, lam = per_element(mu, ne, "mu"), per_element(lam, ne, "lam")
    for s, t1, X, D in linear_element_parts(G, dx, mu, lam):
        yield s, _compose(t1, X, D, _take(lam, s, 0), _take(mu, s, 0))


def linear_element_matrices(G: np.ndarray, dx: np.ndarray, mu: float, lam: float) -> np.ndarray:
    """Small-strain isotropic stiffness of every element, shape (ne, 3 nbf, 3 nbf)."""
    ne, _, nbf, _ = G.shape
    return _collect(ne, 3 * nbf, linear_element_chunks(G, dx, mu, lam))


@njit(cache=True)
def _deformation_gradient(G, ue):
    ne, nq, nbf = G.shape[0], G.shape[1], G.shape[2]
    F = np.empty((ne, nq, 3, 3))
    for e in range(ne):
        for q in range(nq):
            for i in range(3):
                f0 = f1 = f2 = 0.0
                for a in range(nbf):
                    u = ue[e, a, i]
                    f0 += u * G[e, q, a, 0]
                    f1 += u * G[e, q, a, 1]
                    f2 += u * G[e, q, a, 2]
                F[e, q, i, 0] = f0 + (1.0 if i == 0 else 0.0)
                F[e, q, i, 1] = f1 + (1.0 if i == 1 else 0.0)
                F[e, q, i, 2] = f2 + (1.0 if i == 2 else 0.0)
    return F


def deformation_gradient(G: np.ndarray, ue: np.ndarray) -> np.ndarray:
    """F = I + grad u at all quadrature points, shape (ne, nq, 3, 3); ``ue`` is (ne, nbf, 3)
    (one Numba pass: 5 -> 2 ms for 51k points against batched matmul)."""
    return _deformation_gradient(np.ascontiguousarray(G), np.ascontiguousarray(ue, dtype=np.float64))


def svk_stress(F: np.ndarray, mu: float, lam: float) -> np.ndarray:
    """Second Piola–Kirchhoff stress of the SVK law (eq. 7) at deformation gradients F."""
    return svk_pk2(green_lagrange(F - np.eye(3)), mu, lam)


@njit(cache=True)
def _svk_point_stresses(F, w, mu, lam, first_piola):
    """Per quadrature point: the SVK stress times the weight ``w``, with E = (H + H^T + H^T H) / 2,
    H = F - I (the formula of :func:`continuum.material.green_lagrange`, which keeps small
    strains exact); ``first_piola``: P w = F S w, else S w.  One pass instead of the ~10
    array passes of the NumPy expressions (10 -> 1 ms for 51k points)."""
    ne, nq = F.shape[0], F.shape[1]
    out = np.empty_like(F)
    H = np.empty((3, 3))
    S = np.empty((3, 3))
    for e in range(ne):
        for q in range(nq):
            for i in range(3):
                for j in range(3):
                    H[i, j] = F[e, q, i, j] - (1.0 if i == j else 0.0)
            tr = 0.0
            for i in range(3):
                for j in range(i, 3):
                    hh = 0.0
                    for k in range(3):
                        hh += H[k, i] * H[k, j]
                    Eij = 0.5 * (H[i, j] + H[j, i] + hh)
                    S[i, j] = 2.0 * mu * Eij
                    S[j, i] = S[i, j]
                    if i == j:
                        tr += Eij
            for i in range(3):
                S[i, i] += lam * tr
            wq = w[e, q]
            if first_piola:
                for i in range(3):
                    for j in range(3):
                        acc = 0.0
                        for k in range(3):
                            acc += F[e, q, i, k] * S[k, j]
                        out[e, q, i, j] = acc * wq
            else:
                for i in range(3):
                    for j in range(3):
                        out[e, q, i, j] = S[i, j] * wq
    return out


def _point_stresses(F, w, mu, lam, first_piola):
    """:func:`_svk_point_stresses` for scalar or per-element (n_elements,) ``mu``, ``lam``.

    The stress is linear in (mu, lam): with per-element parameters it is composed from the
    two unit-parameter passes, ``mu_e S(1, 0) + lam_e S(0, 1)`` (exact up to round-off; the
    scalar path is the one Numba pass as before)."""
    ne = F.shape[0]
    mu, lam = per_element(mu, ne, "mu"), per_element(lam, ne, "lam")
    if isinstance(mu, float) and isinstance(lam, float):
        return _svk_point_stresses(F, w, mu, lam, first_piola)
    mu, lam = np.broadcast_to(mu, (ne,)), np.broadcast_to(lam, (ne,))
    s_mu = _svk_point_stresses(F, w, 1.0, 0.0, first_piola)
    s_lam = _svk_point_stresses(F, w, 0.0, 1.0, first_piola)
    return mu[:, None, None, None] * s_mu + lam[:, None, None, None] * s_lam


def _gradients_t(G: np.ndarray, G_t: np.ndarray | None) -> np.ndarray:
    if G_t is None:
        ne, nq, nbf, _ = G.shape
        G_t = G.transpose(0, 2, 1, 3).reshape(ne, nbf, nq * 3)
    return G_t


def svk_element_forces(G, dx, ue, mu, lam, G_t=None) -> np.ndarray:
    """Internal nodal forces r[e, a, i] = sum_q P_iJ G_aJ dx of every element.

    Both contractions as batched matrix products, the second with the gradients ``G_t``
    (:attr:`~.model.FemModel.G_t`, formed here if not given), the stresses in one Numba pass:
    75 -> 12 ms for 1,908 HexS2 elements against the former einsum."""
    ne, nq, nbf, _ = G.shape
    P = _point_stresses(deformation_gradient(G, ue), dx, mu, lam, True)  # P dx
    return np.matmul(_gradients_t(G, G_t), P.transpose(0, 1, 3, 2).reshape(ne, nq * 3, 3))


@njit(cache=True)
def _svk_tangent_points(F, w, mu, lam):
    """Per quadrature point: S w (SVK, as :func:`_svk_point_stresses`) and the 6 entries
    (00, 01, 02, 11, 12, 22) of F F^T w."""
    ne, nq = F.shape[0], F.shape[1]
    Sw = _svk_point_stresses(F, w, mu, lam, False)
    FF = np.empty((ne, nq, 6))
    for e in range(ne):
        for q in range(nq):
            c = 0
            for i in range(3):
                for k in range(i, 3):
                    acc = 0.0
                    for K in range(3):
                        acc += F[e, q, i, K] * F[e, q, k, K]
                    FF[e, q, c] = acc * w[e, q]
                    c += 1
    return Sw, FF


@njit(cache=True)
def _gradient_pairs(g):
    """g_a . g_b at every quadrature point for the node pairs a <= b (row-major), (n_s, nq, npair)."""
    m, nq, nbf = g.shape[0], g.shape[1], g.shape[2]
    out = np.empty((m, nq, nbf * (nbf + 1) // 2))
    for e in range(m):
        for q in range(nq):
            p = 0
            for a in range(nbf):
                g0, g1, g2 = g[e, q, a, 0], g[e, q, a, 1], g[e, q, a, 2]
                for b in range(a, nbf):
                    out[e, q, p] = g0 * g[e, q, b, 0] + g1 * g[e, q, b, 1] + g2 * g[e, q, b, 2]
                    p += 1
    return out


def svk_tangent_parts(G, dx, ue, mu, lam, G_t=None):
    """Consistent tangent dr/du in parts, yielded as ``(slice, t1, X6, D)`` (see :func:`_compose`).

    K_(ai)(bk) = sum_q dx [ lam A_ai A_bk + mu A_bi A_ak + mu (F F^T)_ik g_a.g_b
                            + delta_ik g_a.S.g_b ],  with A_ai = F_iJ G_aJ;
    t1 the first q-sum, X_ikab the third (symmetric in ik and ab: 6 x npair entries), D_ab =
    sum_q dx g_a.S.g_b.  The q-sums are batched matrix products (BLAS), the point-wise
    terms single Numba passes (1,908 HexS2 tangents with the gather: 0.30 -> 0.10 s CPU).
    """
    ne, nq, nbf, _ = G.shape
    G_t = _gradients_t(G, G_t)
    mu, lam = per_element(mu, ne, "mu"), per_element(lam, ne, "lam")
    uniform = isinstance(mu, float) and isinstance(lam, float)
    for s in _chunks(ne, 3 * nbf):
        g, w = G[s], dx[s]
        m = g.shape[0]
        gT = g.transpose(0, 1, 3, 2)
        F = deformation_gradient(g, ue[s])
        if uniform:
            Sw, FF = _svk_tangent_points(F, w, mu, lam)  # S dx, sym(F F^T) dx
        else:
            _, FF = _svk_tangent_points(F, w, 0.0, 0.0)
            Sw = _point_stresses(F, w, _take(mu, s, 0), _take(lam, s, 0), False)
        A = np.matmul(g, F.transpose(0, 1, 3, 2)).reshape(m, nq, 3 * nbf)  # A[e,q,(a,i)] = F_iJ g_aJ
        t1 = np.matmul((A * w[:, :, None]).transpose(0, 2, 1), A)
        X6 = np.matmul(FF.transpose(0, 2, 1), _gradient_pairs(g))
        sgT = np.matmul(Sw, gT).reshape(m, nq * 3, nbf)  # [(q,L), b] = S_LJ g_bJ w
        D = np.matmul(G_t[s], sgT)
        yield s, t1, X6, D


def svk_tangent_chunks(G, dx, ue, mu, lam, G_t=None):
    """Consistent tangent dr/du, yielded as ``(slice, k)`` with k (n_s, 3 nbf, 3 nbf) (see
    :func:`svk_tangent_parts`)."""
    ne = G.shape[0]
    mu, lam = per_element(mu, ne, "mu"), per_element(lam, ne, "lam")
    for s, t1, X6, D in svk_tangent_parts(G, dx, ue, mu, lam, G_t):
        yield s, _compose(t1, X6, D, _take(lam, s, 0), _take(mu, s, 0))


def svk_element_tangents(G, dx, ue, mu, lam) -> np.ndarray:
    """Consistent tangent dr/du of every element, shape (ne, 3 nbf, 3 nbf) (see :func:`svk_tangent_parts`)."""
    ne, _, nbf, _ = G.shape
    return _collect(ne, 3 * nbf, svk_tangent_chunks(G, dx, ue, mu, lam))
