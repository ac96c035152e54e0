"""Rigid-body motions of a point set, and the ones a set of supports leaves free.

Both solvers need them: as the near-null space of smoothed-aggregation AMG, and to refuse
a static problem whose supports leave a rigid-body mode free while the load drives it.
"""
import numpy as np

MODE_NAMES = ("translation x", "translation y", "translation z",
              "rotation about x", "rotation about y", "rotation about z")


def rigid_body_modes(points: np.ndarray) -> np.ndarray:
    """(3n, 6) translations and infinitesimal rotations about the centroid of ``points`` (n, 3),
    interleaved DOFs (point p holds 3p, 3p+1, 3p+2)."""
    X = np.asarray(points, dtype=float)
    X = X - X.mean(axis=0)
    n = len(X)
    B = np.zeros((n, 3, 6))
    for c in range(3):
        B[:, c, c] = 1.0
    B[:, 1, 3], B[:, 2, 3] = -X[:, 2], X[:, 1]
    B[:, 0, 4], B[:, 2, 4] = X[:, 2], -X[:, 0]
    B[:, 0, 5], B[:, 1, 5] = -X[:, 1], X[:, 0]
    return B.reshape(3 * n, 6)


def free_rigid_modes(points: np.ndarray, fixed: np.ndarray, constraints: np.ndarray | None = None,
                     rtol: float = 1e-8) -> np.ndarray:
    """Orthonormal basis (3n, k) of the rigid-body motions that vanish on every fixed DOF and
    satisfy the linear constraints ``constraints @ x = 0`` (rows over the 3n DOFs, optional).

    ``fixed`` is a boolean mask of the 3n interleaved DOFs.  k = 0 when the supports remove
    all six modes."""
    B = rigid_body_modes(points)
    scale = np.linalg.norm(B, axis=0)
    B = B / scale
    held = B[np.asarray(fixed, dtype=bool).ravel()]
    if constraints is not None and len(constraints):
        C = np.asarray(constraints, dtype=float)
        CB = C @ B
        held = np.vstack([held, CB / np.maximum(np.linalg.norm(C, axis=1), 1e-300)[:, None]])
    if held.shape[0] == 0:
        null = np.eye(6)
    else:
        # the (m x 6) rows' right singular vectors; the left factor is never needed, so it is
        # not formed (full_matrices only for m < 6, where it is small and vt must be 6 x 6)
        _, s, vt = np.linalg.svd(held, full_matrices=held.shape[0] < 6)
        s = np.concatenate([s, np.zeros(6 - s.size)])
        null = vt[s <= rtol * max(1.0, s.max())]
    if null.size == 0:
        return np.zeros((B.shape[0], 0))
    Q, _ = np.linalg.qr(B @ null.T)
    return Q


def describe_modes(Q: np.ndarray, points: np.ndarray) -> str:
    """Names of the rigid-body motions spanned by the columns of ``Q`` (e.g. 'translation y')."""
    B = rigid_body_modes(points)
    B = B / np.linalg.norm(B, axis=0)
    weight = np.linalg.norm(B.T @ Q, axis=1)
    return ", ".join(n for n, w in zip(MODE_NAMES, weight) if w > 1e-6) or "none"
