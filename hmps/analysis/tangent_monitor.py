"""The stability of an HMPS state along a nonlinear path, for :class:`continuum.monitor.PathMonitor`
(the path tangent comes from :mod:`hmps.analysis.path`), and the tracking factor of the path solves.

:class:`HmpsStability` ``lowest(u)``: ``mu = nu_min(u) / nu_min(0)`` with ``nu_min`` the smallest
eigenvalue of ``K_T(u) phi = nu M phi`` on the admissible space (free DOFs, mean constraints), K_T
the exact matrix-free tangent (:class:`hmps.static.tangent.TangentOperator`), M the particle
masses (per unit volume: the densities): the square of the lowest natural frequency of the
prestressed state over the unloaded one's, 1 unloaded, ``1 - P/P_cr`` on an Euler column, 0 at a
critical point, negative beyond.  ARPACK shift-invert about 0, ``K_T^-1`` applied by the path's
MINRES on the factor tracked at u (a few iterations each; ~10-15 applications): where the tracked
Cholesky passed, the eigenvalue nearest 0 is the lowest.  Where it failed (or was rejected), the
lowest comes from :func:`continuum.monitor.lowest_eigenvalue`: the negative pivots c of an LDL^T of
the free-DOF tangent (:class:`ShiftedFactor`, one factorization), the c + 1 eigenvalues nearest 0,
and, unless c of them are negative, shifts below the spectrum (one factorization each, then
shift-invert about the shift with MINRES preconditioned by its factor, definite there).  The initial
stiffness as the metric (``K_T phi = mu K0 phi``, tried first) is not objective: a rigid rotation
of a slender member moves the K0-relative eigenvalues by O(rotation x length / depth) (measured on
Lee's frame: 0.21 at 4 % of its first critical load), so only its sign means something there.

:class:`TrackingFactor`: the PARDISO Cholesky of the tangent at a recent state, for the path's
MINRES solves (:mod:`hmps.analysis.path`); whether its factorization at a monitored state
succeeded (the tangent definite on the free DOFs) is recorded (``definite``).  A factor that passed
Cholesky but that MINRES finds indefinite (a nearly singular tangent, met in double precision near
Lee's frame's limit point) is replaced by the unloaded tangent's (:meth:`TrackingFactor.reject`).
"""
import numpy as np
from scipy.sparse.linalg import ArpackNoConvergence, LinearOperator, eigsh, minres

from continuum.errors import NotConvergedError
from continuum.monitor import lowest_eigenvalue
from linear_algebra.pardiso import PardisoError

from ..static.preconditioners.direct import PardisoPreconditioner
from ..static.tangent import TangentOperator
from .buckling import Admissible


class TrackingFactor(PardisoPreconditioner):
    """The tangent's factor, refactorized at a state by :meth:`track` if the tangent is definite
    there, else kept at the last definite state (the base class falls back to u = 0)."""

    def __init__(self, model, ea=None, precision="single"):
        super().__init__(model, ea=ea, precision=precision)
        self.last = None
        self.state = None  # the state of the last track()
        self.refused = None  # a state whose factor MINRES refused (see reject)
        self.tracked = self.kept = 0

    def at(self, u) -> bool:
        """True if the factor was last tracked at the state ``u``."""
        return self.state is not None and np.array_equal(self.state, np.ravel(u))

    def track(self, u) -> bool:
        self.state = np.array(u, dtype=float).ravel()
        try:
            self.chol.factorize(u)
            self.last = np.array(u, dtype=float)
            self.tracked += 1
            ok = True
        except PardisoError as e:
            if e.code != -4:
                raise
            self.chol.factorize(self.last)
            self.kept += 1
            ok = False
        self._border()
        return ok

    def reject(self, u):
        """The factor tracked at ``u`` is not definite although its Cholesky passed (a nearly singular
        tangent; MINRES refuses it): factorize the unloaded tangent instead (definite), and do not
        track at ``u`` again."""
        self.chol.factorize(None)
        self.last = None
        self.state = np.array(u, dtype=float).ravel()
        self.refused = self.state.copy()
        self.kept += 1
        self._border()

    def rejected(self, u) -> bool:
        """True if the factor at ``u`` was rejected (:meth:`reject`) and the unloaded one is in use."""
        return self.refused is not None and np.array_equal(self.refused, np.ravel(u))


class ShiftedFactor(PardisoPreconditioner):
    """The double-precision factor of ``K_T(u) - sigma M`` (Bunch-Kaufman: :meth:`at` returns its count
    of negative pivots), the shift-invert operator of :class:`HmpsStability` below the spectrum."""

    def __init__(self, model, ea, mass):
        super().__init__(model, ea=ea, precision="double")
        self.mass_free = mass[self.chol.free]

    def at(self, u, sigma: float) -> int:
        self.chol.factorize(u, diagonal=-sigma * self.mass_free, indefinite=True)
        self._border()
        return self.chol.negative


class HmpsStability:
    """``lowest(u, X0) -> (mu_min, X)`` of a particle model (flat 3n states) for a PathMonitor;
    ``solve(u, b)``: ``K_T(u)^-1 b`` to a tight tolerance (the path's MINRES on ``factor``, the
    :class:`TrackingFactor` it tracks at u).  ``negative``: the count of negative eigenvalues at
    every monitored state (0 where the tracked Cholesky passed; else the negative pivots of the
    LDL^T of the free-DOF tangent, an upper bound of the count on the admissible space)."""

    def __init__(self, model, solve, factor, ea=None, seed: int = 0, tol: float = 1e-6, budget: int = 30,
                 accept: float = 1e-5):
        self.model = model
        self.ea = model.ea if ea is None else ea
        self.P = Admissible(model)
        self.mass = np.repeat(model.density, 3)
        self.solve, self.factor = solve, factor
        self.seed, self.tol, self.budget, self.accept = seed, tol, budget, accept
        self.nu0 = None
        self.shifted = None  # a ShiftedFactor, made at the first state that is not definite
        self.applications, self.definite, self.negative, self.shifts = [], [], [], []

    def _shifted_inverse(self, u, KT, sigma):
        """``b -> (K_T(u) - sigma M)^-1 b`` on the admissible space: MINRES preconditioned by the
        shifted factor (definite: sigma is below the spectrum), to a true relative residual ``accept``."""
        P, n = self.P, u.size
        A = LinearOperator((n, n), matvec=lambda x: P(KT(P(x))) - sigma * P(self.mass * P(x)), dtype=float)
        M = LinearOperator((n, n), matvec=lambda r: P(self.shifted(P(r))), dtype=float)

        def inverse(b):
            b = P(b)
            y, _ = minres(A, b, M=M, rtol=0.1 * self.accept, maxiter=200)
            true = np.linalg.norm(b - A @ y) / max(np.linalg.norm(b), 1e-300)
            if not true <= self.accept:
                raise NotConvergedError(f"MINRES: shifted tangent solve reached a relative residual {true:.2e}",
                                        stats={"residual": true, "shift": sigma})
            return y
        return inverse

    def _nu(self, u, X0, definite=True):
        """The lowest eigenvalue of ``K_T(u) phi = nu M phi``, its vector and the search's information
        (:func:`continuum.monitor.lowest_eigenvalue`: shift-invert about 0 by the path's solves; below the
        spectrum by :class:`ShiftedFactor` where the tangent is not definite)."""
        P, n = self.P, u.size
        KT = TangentOperator(self.model, np.reshape(u, (self.model.n, 3)), ea=self.ea, diag_fixed=0.0)
        op = lambda f: LinearOperator((n, n), matvec=f, dtype=float)
        count = [0]

        def counted(inverse):
            def apply(b):
                count[0] += 1
                return inverse(b)
            return apply
        v0 = P(self.factor(P(np.random.default_rng(self.seed).standard_normal(n)))) if X0 is None else X0[:, 0]

        def nearest(sigma, k):
            inverse = (lambda b: self.solve(u, P(b))) if sigma == 0.0 else self._shifted_inverse(u, KT, sigma)
            try:
                return eigsh(op(lambda x: P(KT(P(x)))), k=k, M=op(lambda x: P(self.mass * P(x))), sigma=sigma,
                             which="LM", v0=v0, OPinv=op(counted(inverse)), tol=self.tol, maxiter=self.budget,
                             ncv=max(12, 2 * k + 2))
            except ArpackNoConvergence as e:
                raise NotConvergedError(f"the tangent's eigenvalues nearest {sigma:.3g} did not converge in "
                                        f"{count[0]} applications", stats={"applications": count[0]}) from e

        def negatives(sigma):
            if sigma == 0.0 and definite:
                return 0
            if self.shifted is None:
                self.shifted = ShiftedFactor(self.model, self.ea, self.mass)
            return self.shifted.at(u, sigma)
        nu, phi, info = lowest_eigenvalue(nearest, negatives)
        self.applications.append(count[0])
        return nu, phi, info

    def lowest(self, u, X0=None):
        if self.nu0 is None:
            zero = np.zeros_like(u)
            if not self.factor.at(zero):
                self.factor.track(zero)
            self.nu0 = self._nu(zero, None)[0]
        if not self.factor.at(u):
            self.factor.track(u)
        definite = self.factor.last is not None and np.array_equal(self.factor.last, np.ravel(u))
        self.definite.append(definite)
        nu, phi, info = self._nu(u, X0, definite)
        self.negative.append(info["negative"])
        self.shifts.append(len(info["shifts"]))
        return nu / self.nu0, np.column_stack([phi, phi])

    def release(self):
        if self.shifted is not None:
            self.shifted.release()
            self.shifted = None
