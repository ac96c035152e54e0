"""Small-strain linear elasticity on a :class:`~.model.FemModel`, and the model's reduced solver.

This module owns the mapping of a model onto its free-dof linear systems:
:func:`reduced_solver` (the per-model :class:`~.solvers.ReducedSolver`, created on first
use and kept on the model with its pattern, gather map and PARDISO analysis),
:func:`assemble_reduced` / :func:`solve_system` (element matrices -> reduced block data ->
solve, with the right-hand side ``f_f - K_fp u_p`` of prescribed displacements computed at
element level from the elements that touch a prescribed value) and :func:`solve_linear`.
The linear stiffness is computed once per class of congruent elements
(:func:`~.assembly.element_classes`) and gathered into the pattern in one pass.
``method="superlu"`` runs the former path (full matrix through ``Scatter``,
``K[free][:, free]``, ordering, ``A[p][:, p]``, SuperLU), kept as the reference; models
with mean constraints or with several materials (per-element Lame parameters) take the
full-matrix path at every method (:func:`full_matrix_path`).

Measured (``reports/benchmarks/fem_linear_algebra.json``), HexS2 cantilever 0.16 x 0.02 x
0.02 m, 8 elements through the depth, 59,427 dofs: ``solve_linear`` (the model built
apart) see the module docstring of :mod:`.solvers` and the report.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from continuum.kinematics import rigid_body_modes

from .assembly import element_classes, linear_class_parts, linear_element_matrices
from .model import FemModel
from .ordering import free_dof_order
from .solvers import DEFAULT_RTOL, ReducedSolver, SolveInfo, resolve_method, single_threaded_blas, solve


@dataclass
class LinearResult:
    """Displacement vector ``u`` (3 N,), solver report and assembly time [s]."""

    model: FemModel
    u: np.ndarray
    solve_info: SolveInfo
    assembly_time: float

    @property
    def wall_time(self) -> float:
        """Build + assembly + solve wall time [s]."""
        return self.model.build_time + self.assembly_time + self.solve_info.wall_time


def stiffness(model: FemModel):
    """Global small-strain stiffness matrix (CSR, all dofs)."""
    mu, lam = model.lame()
    return model.scatter.matrix(linear_element_matrices(model.G, model.dx, mu, lam))


def reduced_system(model: FemModel, K, rhs, u_fixed=None):
    """Restrict ``K u = rhs`` to the free dofs, with the fixed dofs at ``u_fixed`` (full vector,
    None: zero): ``K_ff x = rhs_f - K_fp u_p`` (full-matrix route, used by ``method="superlu"``)."""
    free = model.free
    Kf = K[free]
    b = rhs[free]
    if u_fixed is not None and np.any(u_fixed[model.fixed]):
        b = b - Kf[:, model.fixed] @ u_fixed[model.fixed]
    return Kf[:, free], b


def near_nullspace(model: FemModel) -> np.ndarray:
    """Rigid-body modes restricted to the free dofs (AMG near-null space)."""
    return rigid_body_modes(model.basis.doflocs.T)[model.free]


def fill_ordering(model: FemModel) -> np.ndarray:
    """Nested-dissection permutation of the free dofs (for the direct solver)."""
    return free_dof_order(model.mesh.p, model.basis.doflocs, model.free, model.n_dof)


class Elimination:
    """The free dofs with the mean constraints eliminated: ``u_free = T x``.

    Constraint k, ``sum_d w_d u_d = 0``, makes its dof of largest weight a slave,
    ``u_s = -sum_(d != s) (w_d / w_s) u_d``; ``T`` is the identity on the other free dofs.
    Systems become ``T^T A T x = T^T b`` (still symmetric positive definite)."""

    def __init__(self, model: FemModel):
        position = np.full(model.n_dof, -1)
        position[model.free] = np.arange(model.free.size)
        slaves, rows, cols, vals = [], [], [], []
        for dofs, w in model.constraints:
            p = position[dofs]
            s = int(np.argmax(np.abs(w)))
            slaves.append(p[s])
            others = np.delete(np.arange(len(dofs)), s)
            rows += [np.full(others.size, p[s])]
            cols += [p[others]]
            vals += [-w[others] / w[s]]
        self.kept = np.setdiff1d(np.arange(model.free.size), slaves)
        reduced = np.full(model.free.size, -1)
        reduced[self.kept] = np.arange(self.kept.size)
        r = np.concatenate([self.kept] + rows)
        c = np.concatenate([np.arange(self.kept.size)] + [reduced[x] for x in cols])
        v = np.concatenate([np.ones(self.kept.size)] + vals)
        self.T = sp.csr_matrix((v, (r, c)), shape=(model.free.size, self.kept.size))
        C = np.zeros((len(model.constraints), model.free.size))
        for k, (dofs, w) in enumerate(model.constraints):
            C[k, position[dofs]] = w
        self.C = C
        self._CCt = C @ C.T

    def project(self, r: np.ndarray) -> np.ndarray:
        """A free-dof force vector without the part the constraints carry (their reactions)."""
        return r - self.C.T @ np.linalg.solve(self._CCt, self.C @ r)


def elimination(model: FemModel):
    """The model's :class:`Elimination` (built once), or None without mean constraints."""
    if not model.constraints:
        return None
    if getattr(model, "_elimination", None) is None:
        model._elimination = Elimination(model)
    return model._elimination


def solve_reduced(model: FemModel, A, b, method: str = "auto", rtol: float = DEFAULT_RTOL):
    """Solve a reduced (free-dof) system of ``model`` given as a full matrix (one-shot interface),
    with the mean constraints eliminated if the model has any."""
    el = elimination(model)
    ordering = fill_ordering(model)
    if el is None:
        return solve(A, b, method=method, rtol=rtol, near_nullspace=near_nullspace(model),
                     degree=model.degree, ordering=ordering)
    reduced = np.full(model.free.size, -1)
    reduced[el.kept] = np.arange(el.kept.size)
    order = reduced[ordering]
    x, info = solve((el.T.T @ A @ el.T).tocsr(), el.T.T @ b, method=method, rtol=rtol,
                    near_nullspace=near_nullspace(model)[el.kept], degree=model.degree, ordering=order[order >= 0])
    return el.T @ x, info


def full_matrix_path(model: FemModel, method: str) -> bool:
    """Whether the model's systems go the full-matrix way (:func:`solve_reduced`): the ``superlu``
    reference, and models with mean constraints (their elimination ``T^T A T`` is not on the
    reduced block pattern of :class:`~.solvers.ReducedSolver`) and models of several materials
    (per-element Lame parameters; the class-based parts assume one material)."""
    return model_method(model, method) == "superlu" or bool(model.constraints) or model.multi_material


def model_method(model: FemModel, method: str) -> str:
    """The concrete method (``direct``, ``amg``, ``superlu``) of ``method`` for this model."""
    return resolve_method(method, model.free.size, model.degree)


def reduced_solver(model: FemModel, method: str = "auto") -> ReducedSolver:
    """The model's solver for ``method`` (``auto``, ``direct`` or ``amg``), created on first use
    and kept on the model with its pattern, gather map and factorization state."""
    method = model_method(model, method)
    if method == "superlu":
        raise ValueError("method 'superlu' runs the full-matrix path; it has no reduced solver")
    solver = model._solvers.get(method)
    if solver is None:
        nns = near_nullspace(model) if method == "amg" else None
        solver = model._solvers[method] = ReducedSolver(model.reduced, method, nns)
    return solver


def assemble_reduced(model: FemModel, chunks=None, u_fixed: np.ndarray | None = None, parts=None):
    """Block data of the reduced matrix from element-matrix ``chunks`` ``(slice, k)``, or from
    ``parts`` ``(slice, t1, X, D)`` of the model's material (fused, :mod:`.assembly`); with a
    non-zero ``u_fixed`` (full vector) also ``K_fp u_p`` on the free dofs (else None)."""
    pattern = model.reduced
    up = None
    if u_fixed is not None and np.any(u_fixed[model.fixed]):
        up = np.zeros(model.n_dof)
        up[model.fixed] = u_fixed[model.fixed]
    if parts is not None:
        mu, lam = model.lame()
        out = pattern.assemble_parts(parts, lam, mu, up)
    else:
        out = pattern.assemble(chunks, up)
    return (out, None) if up is None else out


def prescribed(model: FemModel, load_factor: float = 1.0) -> np.ndarray:
    """Full displacement vector: ``load_factor`` times the prescribed values on the fixed dofs, zero elsewhere."""
    return load_factor * model.u_fixed if model.u_fixed is not None else np.zeros(model.n_dof)


def solve_system(model: FemModel, rhs: np.ndarray, method: str = "auto", rtol: float = DEFAULT_RTOL,
                 chunks=None, parts=None):
    """Solve ``K u = rhs`` (K from element-matrix ``chunks`` or ``parts``, see
    :func:`assemble_reduced`) with the model's supports and their prescribed values; returns
    ``(u, SolveInfo, assembly_time)``.  The factor is released afterwards (the PARDISO
    analysis is kept on the model)."""
    t0 = time.perf_counter()
    u = prescribed(model)
    solver = reduced_solver(model, method)
    data, kfp = assemble_reduced(model, chunks, u, parts)
    b = rhs[model.free] if kfp is None else rhs[model.free] - kfp
    t_asm = time.perf_counter() - t0
    try:
        t1 = time.perf_counter()
        solver.factorize(data)
        t_fac = time.perf_counter() - t1
        x, info = solver.solve(b, rtol)
        info.wall_time += t_fac
        info.factor_time += t_fac
    finally:
        solver.release_factor()
    u[model.free] = x
    return u, info, t_asm


def solve_linear(model: FemModel, method: str = "auto", rtol: float = DEFAULT_RTOL) -> LinearResult:
    """Solve the linear-elastic problem K u = f with the model's supports (and their prescribed
    displacements) and loads."""
    if model_method(model, method) == "superlu":
        return _solve_linear(model, method, rtol)
    with single_threaded_blas():
        return _solve_linear(model, method, rtol)


def _solve_linear(model, method, rtol):
    mat = model.material
    if full_matrix_path(model, method):
        t0 = time.perf_counter()
        K = stiffness(model)
        u = prescribed(model)
        A, b = reduced_system(model, K, model.f_ext, u)
        t_asm = time.perf_counter() - t0
        x, info = solve_reduced(model, A, b, model_method(model, method), rtol)
        u[model.free] = x
        return LinearResult(model, u, info, t_asm)
    t0 = time.perf_counter()
    rep, inverse = element_classes(model.mesh.p, model.mesh.t, model.G, model.dx)
    parts = linear_class_parts(model.G, model.dx, mat.mu, mat.lam, rep, inverse)
    t_classes = time.perf_counter() - t0
    u, info, t_asm = solve_system(model, model.f_ext, method, rtol, parts=parts)
    t_asm += t_classes
    return LinearResult(model, u, info, t_asm)
