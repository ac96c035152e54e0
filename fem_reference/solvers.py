"""Linear-system solvers with a mandatory residual check.

* ``direct``: SuperLU without pivoting (the matrices are SPD) on the matrix permuted by
  a fill-reducing ``ordering`` (geometric nested dissection, :mod:`.ordering`); without
  one, SuperLU's ``MMD_AT_PLUS_A`` (reference-notes: 4x faster than the default COLAMD).
  Measured, HexS2 cantilever 59k dofs: MMD 25 s, nested dissection 10 s.
* ``amg``: conjugate gradients preconditioned by pyamg smoothed aggregation built with
  the six rigid-body modes as near-null space.  Excellent for Hex1, unreliable for
  quadratic elements (reference-notes), hence ``auto`` uses it only for large linear
  (degree-1) systems.

Whatever the method, the true relative residual ``|b - A x| / |b|`` is computed after
the solve; if it exceeds ``rtol`` the solve raises :class:`NotConvergedError` -- an
iterative solve that stopped short (seen: an 8 % low tip deflection) is never returned.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from continuum.errors import InputError, NotConvergedError

DIRECT_LIMIT = 40_000
"""Above this many unknowns ``auto`` switches degree-1 systems to AMG-CG (SuperLU on a
112k-dof Hex1 system took 87 s, AMG-CG 7 s; reference-notes)."""

DEFAULT_RTOL = 1e-8
"""Relative residual |b - A x| / |b| demanded of every solve.  The floating-point floor of
this residual is about 1e-10 on these systems (|A||x| / |b| ~ 1e4 to 1e6; measured), so a
tighter value cannot be met by a direct solve; 1e-8 keeps the read-out error of the
algebraic solve orders of magnitude below the 1e-3 discretisation target (checked by
tests/test_fem_solvers.py: AMG-CG and SuperLU agree to 1e-7 relative)."""

METHODS = ("auto", "direct", "amg")


@dataclass
class SolveInfo:
    """How a linear solve went: method, unknowns, iterations, relative residual, wall time [s]."""

    method: str
    n: int
    iterations: int  # CG iterations, or refinement steps after LU
    residual: float
    wall_time: float


REFINEMENT_STEPS = 3
"""Maximum iterative-refinement steps after the LU solve (each costs one triangular solve)."""


def _factor(A, ordering):
    """SuperLU factor of A (optionally pre-permuted symmetrically by ``ordering``)."""
    try:
        if ordering is None:
            lu = spla.splu(A.tocsc(), permc_spec="MMD_AT_PLUS_A")
            return lu.solve
        Ap = A[ordering][:, ordering].tocsc()
        lu = spla.splu(Ap, permc_spec="NATURAL", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
    except RuntimeError as exc:  # "Factor is exactly singular"
        raise NotConvergedError(f"direct solve failed ({exc}); do the supports remove all rigid-body modes?") from exc

    def apply(r):
        x = np.empty_like(r)
        x[ordering] = lu.solve(r[ordering])
        return x
    return apply


def _direct(A, b, rtol, ordering=None):
    """SuperLU solve followed by iterative refinement until the relative residual <= rtol."""
    lu_solve = _factor(A, ordering)
    x = lu_solve(b)
    if not np.all(np.isfinite(x)):
        raise NotConvergedError("direct solve produced non-finite values (singular matrix?)")
    bnorm = np.linalg.norm(b)
    steps = 0
    while steps < REFINEMENT_STEPS:
        r = b - A @ x
        if np.linalg.norm(r) <= rtol * bnorm:
            break
        x += lu_solve(r)
        steps += 1
    return x, steps


def _amg(A, b, rtol, near_nullspace, maxiter):
    import pyamg

    ml = pyamg.smoothed_aggregation_solver(A, B=near_nullspace, symmetry="hermitian", max_coarse=500)
    res = []
    x = ml.solve(b, tol=0.1 * rtol, maxiter=maxiter, accel="cg", residuals=res)
    return x, len(res) - 1


def solve(A: sp.spmatrix, b: np.ndarray, method: str = "auto", rtol: float = DEFAULT_RTOL,
          near_nullspace: np.ndarray | None = None, degree: int = 1, maxiter: int = 2000,
          ordering: np.ndarray | None = None):
    """Solve ``A x = b`` (A symmetric positive definite); return ``(x, SolveInfo)``.

    ``degree`` is the element degree (selects the method under ``auto``);
    ``near_nullspace`` (n, 6) feeds AMG; ``ordering`` is a fill-reducing permutation for
    the direct solver.  Raises NotConvergedError if the relative
    residual exceeds ``rtol``.
    """
    if method not in METHODS:
        raise InputError("method", f"solver method must be one of {METHODS}, got {method!r}")
    n = A.shape[0]
    if method == "auto":
        method = "amg" if (degree == 1 and n > DIRECT_LIMIT and near_nullspace is not None) else "direct"
    t0 = time.perf_counter()
    bnorm = np.linalg.norm(b)
    if bnorm == 0.0:
        return np.zeros(n), SolveInfo(method, n, 0, 0.0, 0.0)
    if method == "direct":
        x, its = _direct(A, b, rtol, ordering)
    else:
        x, its = _amg(A, b, rtol, near_nullspace, maxiter)
    residual = float(np.linalg.norm(b - A @ x) / bnorm)
    info = SolveInfo(method, n, its, residual, time.perf_counter() - t0)
    if not np.isfinite(residual) or residual > rtol:
        raise NotConvergedError(f"{method} solve reached relative residual {residual:.3e} > rtol {rtol:.1e} "
                                f"after {its} iterations", stats=info)
    return x, info
