"""Nonlinear SVK load paths of a FEM model with their stability.

* :class:`FemPath`: the SVK equilibrium as a :class:`continuum.continuation.PathProblem` over the
  reduced unknowns (free dofs, mean constraints eliminated, :class:`fem_reference.linear.
  Elimination`): residual ``-(f_int(u) - lam f_ext)``, tangent solves by one PARDISO factor of the
  reduced tangent per state (Cholesky while definite, Bunch-Kaufman past a critical point, whose
  inertia counts the negative eigenvalues; free rigid motions as a gauge,
  :class:`fem_reference.buckling.GaugeFactor`).
* :class:`FemStability`: the tangent's lowest eigenvalue in the mass metric relative to the
  unloaded state's, for a :class:`continuum.monitor.PathMonitor` (ARPACK shift-invert about 0 on
  the same factor, whose inertia counts the negative eigenvalues; below the spectrum where the
  eigenvalues nearest 0 are not all the negative ones: :func:`continuum.monitor.lowest_eigenvalue`).
* :func:`run_path`: a monitored load-controlled or arc-length path
  (:func:`continuum.continuation.load_control`, :func:`~continuum.continuation.arc_length`).
"""
from __future__ import annotations

import numpy as np
from scipy.sparse.linalg import ArpackNoConvergence, LinearOperator, eigsh

from continuum.continuation import PathProblem, arc_length, load_control
from continuum.errors import InputError, NotConvergedError
from continuum.monitor import PathMonitor, lowest_eigenvalue
from linear_algebra.threads import solver_threads

from .buckling import GaugeFactor, _order, free_motions, reduced_pair
from .linear import elimination
from .model import FemModel
from .svk import internal_force, tangent


class FemPath:
    """``residual``, ``solve``, ``load`` and ``expand`` of a FEM model (reduced unknowns)."""

    def __init__(self, model: FemModel):
        if model.u_fixed is not None and np.any(model.u_fixed):
            raise InputError("supports", "the path solvers take load-driven models (no prescribed displacement)")
        self.model = model
        el = elimination(model)
        self.T = None if el is None else el.T
        self.order = _order(model, self.T)
        self.Q = free_motions(model, self.T)
        self.load = self.reduce(model.f_ext)
        self._at, self._factor, self._K = None, None, None
        self.factorizations = 0

    def reduce(self, v_full):
        v = v_full[self.model.free]
        return v if self.T is None else self.T.T @ v

    def expand(self, x):
        u = np.zeros(self.model.n_dof)
        u[self.model.free] = x if self.T is None else self.T @ x
        return u

    def residual(self, x, lam):
        return self.reduce(lam * self.model.f_ext - internal_force(self.model, self.expand(x)))

    def factor_at(self, x):
        """The factor of the reduced tangent at ``x`` (kept while x does not change) and the matrix."""
        if self._at is None or not np.array_equal(self._at, x):
            self._K, _, _ = reduced_pair(self.model, tangent(self.model, self.expand(x)), None)
            if self._factor is None:
                self._factor = GaugeFactor(self._K, self.Q, self.order, definite=False)
            else:
                self._factor.refactor(self._K)  # the same pattern: PARDISO's analysis is kept
            self._at = np.array(x, dtype=float)
            self.factorizations += 1
        return self._factor, self._K

    def solve(self, x, B):
        fac, _ = self.factor_at(x)
        return np.column_stack([fac(B[:, j]) for j in range(B.shape[1])])

    def problem(self) -> PathProblem:
        return PathProblem(self.residual, self.solve, self.load, 1.0 / np.sqrt(float(self.load.size)))

    def release(self):
        if self._factor is not None:
            self._factor.release()
            self._factor, self._at = None, None


class FemStability:
    """``lowest(x, X0) -> (mu_min, X)`` of a :class:`FemPath`'s state (reduced unknowns): ``nu_min(x) /
    nu_min(0)``, nu the eigenvalues of ``K_T phi = nu M phi`` with the consistent mass M (the lowest
    natural frequency squared of the prestressed state over the unloaded one's; see
    :mod:`hmps.analysis.tangent_monitor` for why not the initial stiffness), by
    :func:`continuum.monitor.lowest_eigenvalue` on the path's factor (its inertia: ``negative``) and,
    where the eigenvalues nearest 0 are not all the negative ones, on factors of ``K_T - sigma M``
    below the spectrum (``shifts``: how many per state)."""

    def __init__(self, path: FemPath, seed: int = 0):
        from .modal import mass_matrix
        self.path = path
        self.M, _, _ = reduced_pair(path.model, mass_matrix(path.model), None)
        self.seed = seed
        self.nu0 = None
        self._shifted = None  # the GaugeFactor of K_T - sigma M, made at the first shift
        self.negative = []  # negative eigenvalues of the tangent at every monitored state (inertia)
        self.shifts = []

    def _nu(self, x, X0):
        fac, K = self.path.factor_at(x)
        n = K.shape[0]
        v0 = fac(np.random.default_rng(self.seed).standard_normal(n)) if X0 is None else X0[:, 0]
        factors = {0.0: fac}

        def negatives(sigma):
            if sigma == 0.0:
                return fac.negative
            A = (K - sigma * self.M).tocsr()
            if self._shifted is None:
                self._shifted = GaugeFactor(A, self.path.Q, self.path.order, definite=False)
            else:
                self._shifted.refactor(A)
            factors[sigma] = self._shifted
            return self._shifted.negative

        def nearest(sigma, k):
            try:
                return eigsh(K, k=k, M=self.M, sigma=sigma, which="LM", v0=v0, tol=1e-8,
                             OPinv=LinearOperator((n, n), matvec=factors[sigma], dtype=float))
            except ArpackNoConvergence as e:
                raise NotConvergedError(f"ARPACK: the tangent's eigenvalues nearest {sigma:.3g} did not converge",
                                        stats={"converged": len(e.eigenvalues)}) from e
        return lowest_eigenvalue(nearest, negatives)

    def lowest(self, x, X0=None):
        if self.nu0 is None:
            self.nu0 = self._nu(np.zeros_like(x), None)[0]
        nu, phi, info = self._nu(x, X0)
        self.negative.append(info["negative"])
        self.shifts.append(len(info["shifts"]))
        return nu / self.nu0, np.column_stack([phi, phi])

    def release(self):
        if self._shifted is not None:
            self._shifted.release()
            self._shifted = None


def run_path(model: FemModel, control: str, load_factors=None, ds=None, stop=None, max_steps: int = 200,
             tol: float = 1e-8, record=None, on_event: str = "flag", name: str = "model", **options):
    """A monitored path of ``model`` (as :func:`hmps.analysis.path.run_path`): ``control`` "load"
    (through ``load_factors``) or "arc-length" (from the arc length ``ds`` [m] until ``stop(lam,
    u)``); ``record(lam, u)`` with the full displacement after every converged state.  Returns
    (Path, stability record with the tangent's negative eigenvalue counts, statistics)."""
    fp = FemPath(model)
    st = FemStability(fp)
    mon = PathMonitor(st.lowest, lambda x: fp.solve(x, fp.load[:, None])[:, 0], control, on_event, name)

    def on_step(lam, x):
        mon(lam, x)
        if record is not None:
            record(lam, fp.expand(x))
    x0 = np.zeros(fp.load.size)
    with solver_threads(blas=1):
        try:
            if control == "load":
                path = load_control(fp.problem(), x0, load_factors, tol, on_step=on_step)
            else:
                path = arc_length(fp.problem(), x0, ds, lambda lam, x: stop(lam, fp.expand(x)), max_steps, tol,
                                  on_step=on_step, **options)
        finally:
            fp.release()
            st.release()
    out = mon.record()
    out["negative_eigenvalues"] = list(st.negative)
    return path, out, {"factorizations": fp.factorizations, "monitor_shifts": list(st.shifts), **path.stats()}
