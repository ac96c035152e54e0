"""Small-strain linear elasticity on a :class:`~.model.FemModel`."""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from continuum.kinematics import rigid_body_modes

from .assembly import linear_element_matrices
from .model import FemModel
from .ordering import nested_dissection, vector_permutation

from .solvers import DEFAULT_RTOL, SolveInfo, solve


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
    mat = model.material
    return model.scatter.matrix(linear_element_matrices(model.G, model.dx, mat.mu, mat.lam))


def reduced_system(model: FemModel, K, rhs, u_fixed=None):
    """Restrict ``K u = rhs`` to the free dofs, with the fixed dofs at ``u_fixed`` (full vector,
    None: zero): ``K_ff x = rhs_f - K_fp u_p``."""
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
    planes = [np.unique(model.mesh.p[d]) for d in range(3)]
    return vector_permutation(nested_dissection(model.basis.doflocs, planes), model.free, model.n_dof)


def solve_reduced(model: FemModel, A, b, method: str = "auto", rtol: float = DEFAULT_RTOL):
    """Solve a reduced (free-dof) system of ``model`` with the method suited to its size."""
    return solve(A, b, method=method, rtol=rtol, near_nullspace=near_nullspace(model),
                 degree=model.degree, ordering=fill_ordering(model))


def prescribed(model: FemModel, load_factor: float = 1.0) -> np.ndarray:
    """Full displacement vector: ``load_factor`` times the prescribed values on the fixed dofs, zero elsewhere."""
    return load_factor * model.u_fixed if model.u_fixed is not None else np.zeros(model.n_dof)


def solve_linear(model: FemModel, method: str = "auto", rtol: float = DEFAULT_RTOL) -> LinearResult:
    """Solve the linear-elastic problem K u = f with the model's supports (and their prescribed
    displacements) and loads."""
    t0 = time.perf_counter()
    K = stiffness(model)
    u = prescribed(model)
    A, b = reduced_system(model, K, model.f_ext, u)
    t_asm = time.perf_counter() - t0
    x, info = solve_reduced(model, A, b, method, rtol)
    u[model.free] = x
    return LinearResult(model, u, info, t_asm)
