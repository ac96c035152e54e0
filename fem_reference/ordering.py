"""Geometric nested-dissection ordering for structured hexahedral meshes.

SuperLU's minimum-degree orderings give heavy fill on 3-D meshes (HexS2 cantilever,
59k dofs: 117 M factor entries, 25 s).  On a structured mesh a node plane that is an
element boundary separates the elements on its two sides, so recursive bisection at the
middle vertex plane of the longest remaining direction is an exact nested dissection.
Unknowns are ordered (left half, right half, separator) recursively.
"""
from __future__ import annotations

import numpy as np

LEAF_SIZE = 64
"""Nodes below which a block is not split further (ordered naturally)."""


def _dissect(idx, coords, planes, out):
    stack = [(idx, [p for p in planes])]
    # iterative post-order: process (left, right, separator) so separators come last
    result = []
    while stack:
        item = stack.pop()
        if isinstance(item, np.ndarray):
            result.append(item)
            continue
        ids, pl = item
        if ids.size <= LEAF_SIZE:
            result.append(ids)
            continue
        x = coords[:, ids]
        lo, hi = x.min(axis=1), x.max(axis=1)
        inner = [p[(p > lo[d]) & (p < hi[d])] for d, p in enumerate(pl)]
        counts = [len(p) for p in inner]
        d = int(np.argmax([hi[k] - lo[k] if counts[k] else -1.0 for k in range(3)]))
        if counts[d] == 0:
            result.append(ids)
            continue
        cut = inner[d][len(inner[d]) // 2]
        tol = 1e-9 * (hi[d] - lo[d])
        left = ids[x[d] < cut - tol]
        right = ids[x[d] > cut + tol]
        sep = ids[np.abs(x[d] - cut) <= tol]
        # pushed in reverse: left is processed first, separator last
        stack.append(sep)
        stack.append((right, pl))
        stack.append((left, pl))
    out.extend(result)


def nested_dissection(doflocs: np.ndarray, vertex_planes) -> np.ndarray:
    """Permutation of scalar nodes (nested dissection at vertex planes), shape (n,)."""
    out = []
    _dissect(np.arange(doflocs.shape[1]), doflocs, [np.asarray(p) for p in vertex_planes], out)
    return np.concatenate(out)


def vector_permutation(node_perm: np.ndarray, free: np.ndarray, n_dof: int) -> np.ndarray:
    """Order of the free dofs (positions in ``free``) following the node permutation."""
    dof_order = (3 * node_perm[:, None] + np.arange(3)).ravel()
    position = np.full(n_dof, -1)
    position[free] = np.arange(free.size)
    p = position[dof_order]
    return p[p >= 0]
