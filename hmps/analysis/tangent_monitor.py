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
lowest comes from :func:`continuum.monitor.lowest_eigenvalue`: the count c of negative eigenvalues on
the admissible space from an LDL^T of the free-DOF tangent (:class:`ShiftedFactor`, one
factorization, its border's Schur complement for the mean constraints), the c + 1 eigenvalues
nearest 0 by shift-invert on that factor (its solves refined against the matrix-free tangent), and,
unless c of them are negative, shifts below the spectrum (one factorization each, then
shift-invert about the shift the same way).  The initial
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
from scipy.sparse.linalg import ArpackNoConvergence, LinearOperator, eigsh

from continuum.errors import NotConvergedError
from continuum.monitor import lowest_eigenvalue
from linear_algebra.pardiso import PardisoError

from ..static.preconditioners.direct import PardisoPreconditioner
from ..static.tangent import TangentOperator
from .buckling import Admissible


REFINEMENTS = 4
"""Refinement steps of a shifted-factor solve: the factor is of the assembled tangent, which equals the
matrix-free one to round-off (1e-10 relative, tests/test_lowest_eigenvalue.py), so one or two steps
reach the monitor's residual; four leave room for a nearly singular shift."""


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
    """The double-precision factor of ``K_T(u) - sigma M`` (Bunch-Kaufman), the shift-invert operator of
    :class:`HmpsStability` below the spectrum; :meth:`at` returns the count of eigenvalues below sigma
    on the admissible space.

    The count: the factor's negative pivots count those of the anchored free-DOF matrix ``A_a = A +
    s E E^T`` (A = K_T - sigma M); with the border ``W = [E, C^T]`` and ``S = W^T A_a^-1 W - diag(1/s on
    E, 0 on C)`` (:meth:`~hmps.static.preconditioners.direct.PardisoPreconditioner._border`), the matrix
    ``B = [[A_a, W], [W^T, diag(1/s, 0)]]`` has the inertia of A_a plus that of -S (Haynsworth), and,
    eliminating the anchor block (1/s > 0) first, k positive eigenvalues plus the inertia of the
    constrained system ``[[A, C^T], [C, 0]]``, which is that of A on ``C x = 0`` plus (m, m, 0) for m
    independent constraints (Gould).  So ``negatives = neg(A_a) + pos(S) - m``; the gauge motions
    (zero on the constraint set, zero in S to its 1e-10 cut) count as neither."""

    def __init__(self, model, ea, mass):
        super().__init__(model, ea=ea, precision="double")
        self.mass_free = mass[self.chol.free]
        self.constraints = 0 if self.W is None else self.W.shape[1] - self.n_anchor

    def at(self, u, sigma: float) -> int:
        self.chol.factorize(u, diagonal=-sigma * self.mass_free, indefinite=True)
        self._border()
        if self.W is None:
            return self.chol.negative
        return self.chol.negative + self.border_positive - self.constraints


class HmpsStability:
    """``lowest(u, X0) -> (mu_min, X)`` of a particle model (flat 3n states) for a PathMonitor;
    ``solve(u, b)``: ``K_T(u)^-1 b`` to a tight tolerance (the path's MINRES on ``factor``, the
    :class:`TrackingFactor` it tracks at u).  ``negative``: the count of negative eigenvalues at
    every monitored state (0 where the tracked Cholesky passed; else from the LDL^T of the free-DOF
    tangent and its border, :class:`ShiftedFactor`)."""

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
        """``b -> (K_T(u) - sigma M)^-1 b`` on the admissible space: the shifted factor's solve (the exact
        inverse of the assembled matrix, definite or not) refined against the matrix-free operator
        until the true relative residual is at most ``accept`` (:data:`REFINEMENTS` steps at most)."""
        P = self.P
        A = lambda x: P(KT(P(x))) - sigma * P(self.mass * P(x))
        F = lambda r: P(self.shifted(P(r)))

        def inverse(b):
            b = P(b)
            y = F(b)
            for _ in range(REFINEMENTS):
                r = b - A(y)
                true = np.linalg.norm(r) / max(np.linalg.norm(b), 1e-300)
                if true <= self.accept:
                    return y
                y = y + F(r)
            raise NotConvergedError(f"shifted tangent solve: relative residual {true:.2e} after {REFINEMENTS} "
                                    "refinements", stats={"residual": true, "shift": sigma})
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
            shifted = sigma != 0.0 or not definite  # the shifted factor was made at sigma by negatives(sigma)
            inverse = self._shifted_inverse(u, KT, sigma) if shifted else (lambda b: self.solve(u, P(b)))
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
