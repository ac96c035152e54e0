"""Block Jacobi: the inverse 3x3 diagonal blocks of the HMPS tangent (exact, assembled-free;
by the direct formula of :func:`hmps.static.assembly.diagonal_blocks`).

It acts on the true operator, so it sees the near-zero-energy (checkerboard) modes of the
unstabilized method that an FEM-based preconditioner treats as stiff.
"""
import numpy as np
from numba import njit, prange

from ...kernels.types import OPTS
from .. import tangent as tg


def block_jacobi_inverse(model, u, ea, fixed, blocks=None, rows=False):
    """Inverse 3x3 diagonal blocks (n, 3, 3) of the tangent with the fixed DOFs decoupled
    (``fixed``: the operator's diagonal there, flat 3n).  ``blocks``: the diagonal blocks at
    ``u`` if already at hand; ``rows``: compute them by the original row kernel
    (:func:`hmps.static.tangent.tangent_diagonal_blocks_by_rows`) instead of the direct formula."""
    if blocks is not None:
        D = np.array(blocks, dtype=float)
    elif rows:
        D = tg.tangent_diagonal_blocks_by_rows(model, u, ea=ea)
    else:
        D = tg.tangent_diagonal_blocks(model, u, ea=ea)
    free = model.mask
    D = D * free[:, :, None] * free[:, None, :]
    fixed = np.asarray(fixed, dtype=float).reshape(-1, 3)
    for c in range(3):
        D[:, c, c] += np.where(free[:, c] > 0, 0.0, np.where(fixed[:, c] > 0, fixed[:, c], 1.0))
    return np.ascontiguousarray(np.linalg.inv(D))


@njit(parallel=True, **OPTS)
def _apply_blocks(Dinv, r, out):
    for i in prange(Dinv.shape[0]):
        r0, r1, r2 = r[3 * i], r[3 * i + 1], r[3 * i + 2]
        for c in range(3):
            out[3 * i + c] = Dinv[i, c, 0] * r0 + Dinv[i, c, 1] * r1 + Dinv[i, c, 2] * r2


def apply_blocks(Dinv, r, out):
    _apply_blocks(Dinv, np.ascontiguousarray(r, dtype=float).ravel(), out)
    return out
