"""The HMPS equilibrium as a :class:`continuum.continuation.PathProblem`: load control and
arc-length continuation with Newton–Krylov.

Unknowns: the flat displacement (3n; fixed DOFs stay zero).  The residual is that of
:class:`hmps.static.newton_krylov.Equilibrium` (``mask (f_int(u) + lam f_ext)``, projected on
the mean-displacement constraints, relative to the model's reference force); each tangent solve
is MINRES on the exact matrix-free tangent (:class:`hmps.static.tangent.TangentOperator`, which
may be indefinite past a critical point) on the admissible space, preconditioned by the PARDISO
Cholesky of the assembled tangent of a recent state (:class:`hmps.analysis.tangent_monitor.
TrackingFactor`: the last converged state, refreshed within a step when MINRES slows down; kept at
the last definite state where the tangent is indefinite): a few iterations on a stable branch, and
close on an unstable one.  The factor is double precision (:data:`FACTOR_PRECISION`).  The
particle kernels of a path run on one thread below
:data:`hmps.dynamics.integrator.PARALLEL_MIN_PAIRS` neighbour pairs (the policy of the explicit
dynamics, :func:`~hmps.dynamics.integrator.kernel_threads`): a path makes thousands of
matrix-free tangent products of a few milliseconds, and on a loaded machine each parallel
region waits for a descheduled thread (measured on the shared 2-core machine, Lee's frame at L
= 0.15 m, l0 = 10 mm, 192 particles, two arc-length steps: 7 ms per tangent-product kernel on 2
threads, 62 s in all, against 2.7 s on one thread).  (The
load-stepped solver of :mod:`hmps.static.newton_krylov` keeps the u = 0 factor and CG, which
stops at the first indefinite iterate: at the knee of an imperfect column, measured.)
"""
import contextlib

import numba
import numpy as np
from scipy.sparse.linalg import LinearOperator, minres

from continuum.continuation import PathProblem, arc_length, load_control
from continuum.errors import InputError, NotConvergedError
from continuum.monitor import PathMonitor

from ..dynamics.integrator import kernel_threads
from ..static.newton_krylov import Equilibrium
from ..static.tangent import TangentOperator
from linear_algebra.threads import solver_threads
from .buckling import Admissible
from .tangent_monitor import HmpsStability, TrackingFactor


RESTARTS = 4
"""MINRES runs per tangent solve, each from the last one's answer, until the true relative residual
is at most ``accept`` (1e-7: Newton then converges as with exact solves; the single-precision
factor, where used, makes the preconditioned residual a poor measure of the true one, measured 1e-9 -> 1e-6)."""


MONITOR_ACCEPT = 1e-4
"""True relative residual of the stability monitor's shift-invert solves.  Near a critical point K_T
is nearly singular and MINRES stalls: at a few 1e-7 on the imperfect 0.4 m column at 3.3 mm (E_a = 0),
at 1.04e-5 with Kondo's E_a = E (30 load steps, one thread, at 1.25-1.3 P_cr where mu_min is 2.6e-3 -
1.7e-3 of the unloaded one; measured), which the former 1e-5 refused.  A solve to a true relative
residual eta applies K_T^-1 with an error of at most eta ||K_T^-1||, so the dominant Ritz value of the
shift-invert operator (1 / the eigenvalue nearest the shift) moves by at most eta relative: 1e-4
moves mu_min by at most ~1e-4 (|mu_min| + |shift| / nu0), a decade below the monitor's flag
threshold MU_TOL = 1e-3 even at a shifted solve.  Newton's own solves keep ``accept``."""


FACTOR_PRECISION = "double"
"""Precision of the tracked factor.  A slender member's tangent is ill-conditioned enough that a
single-precision factor is a poor inverse even at its own state: measured on Lee's frame (L =
0.15 m, l0 = 5 mm, 1536 particles, 2 arc-length steps, same run): 8-12 MINRES iterations per
monitor solve with the single factor against 2 with the double one, 669 -> 270 Krylov iterations
in all, 74 -> 23 s (a double factorization costs up to twice a single one, and the path needs
~6 of them against ~60 MINRES iterations saved per step)."""


INDEFINITE = ("indefinite preconditioner", "non-symmetric matrix")
"""scipy's MINRES messages for a preconditioner that is not positive definite: checked before the first
iteration ("indefinite preconditioner") or met during one (``r M^-1 r < 0``, which scipy words as
"non-symmetric matrix"; the tangent operator itself is symmetric to 1e-17, measured on Lee's frame at
L = 0.15 m, 5 mm, E_a = 0, 1, 2.87, u = 0 and a random state): both mean the tracked factor is to be
rejected (:meth:`TrackingFactor.reject`)."""


REFRESH_ITS = 12
"""MINRES iterations beyond which the factor is refreshed at the next solve's state (a factor of the
state itself needs 1-3; the stability monitor refactorizes at every converged state anyway, so
within a step the factor of the last converged state is used until it stops working)."""


class HmpsPath:
    """``residual``, ``solve`` and ``load`` of a particle model (see the module docstring)."""

    def __init__(self, model, ea=None, krylov_rtol: float = 1e-10, accept: float = 1e-7, max_krylov: int = 3000,
                 precision: str = FACTOR_PRECISION):
        if model.prescribed:
            raise InputError("supports", "the path solvers take load-driven models (no prescribed displacement)")
        model.check_static_problem()
        self.model = model
        self.ea = model.ea if ea is None else ea
        self.eq = Equilibrium(model, self.ea)
        self.P = Admissible(model)
        self.factor = TrackingFactor(model, ea=self.ea, precision=precision)
        self.load = self.P((model.fext * model.mask).ravel())
        self.rtol, self.accept, self.max_krylov = krylov_rtol, accept, max_krylov
        self.krylov_iterations = []
        self.stale = True  # refactorize before the next solve (set when MINRES slows down)

    def residual(self, x, lam):
        return self.eq.at(np.asarray(x, dtype=float), lam)[0]

    def solve(self, x, B, accept=None):
        """``K_T(x)^-1 B`` column by column, each to a true relative residual of ``accept`` (default:
        the path's)."""
        accept = self.accept if accept is None else accept
        if self.stale and not self.factor.at(x):
            self.factor.track(x)
        K = TangentOperator(self.model, np.reshape(x, (self.model.n, 3)), ea=self.ea, diag_fixed=0.0)
        P, n = self.P, x.size
        A = LinearOperator((n, n), matvec=lambda v: P(K(P(v))), dtype=float)
        M = LinearOperator((n, n), matvec=lambda v: P(self.factor(P(v))), dtype=float)
        out = np.empty_like(B, dtype=float)
        for j in range(B.shape[1]):
            b = B[:, j]
            count, y = [0], np.zeros(n)
            for _ in range(RESTARTS):  # MINRES stops on the preconditioned residual: restart until the true one is met
                try:
                    y, _ = minres(A, b, x0=y, M=M, rtol=self.rtol, maxiter=self.max_krylov,
                                  callback=lambda _: count.__setitem__(0, count[0] + 1))
                except ValueError as e:  # a nearly singular tangent's factor passed Cholesky but is not definite
                    if not any(m in str(e) for m in INDEFINITE) or self.factor.rejected(x):
                        raise
                    self.factor.reject(x)
                    continue
                true = np.linalg.norm(b - A @ y) / max(np.linalg.norm(b), 1e-300)
                if true <= accept:
                    break
            if not true <= accept:
                raise NotConvergedError(f"MINRES: tangent solve reached a relative residual {true:.2e} in "
                                        f"{count[0]} iterations", stats={"iterations": count[0], "residual": true})
            self.krylov_iterations.append(count[0])
            self.stale = count[0] > REFRESH_ITS
            out[:, j] = y
        return out

    def problem(self) -> PathProblem:
        return PathProblem(self.residual, self.solve, self.load, 1.0 / np.sqrt(float(self.P.mask.sum())))

    def release(self):
        self.factor.release()


@contextlib.contextmanager
def _threads(model, threads):
    """The kernels' thread count for a path: :func:`kernel_threads` (None) or ``threads``."""
    if threads is None:
        with kernel_threads(model):
            yield
        return
    previous = numba.get_num_threads()
    numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
    try:
        yield
    finally:
        numba.set_num_threads(previous)


def run_path(model, control: str, load_factors=None, ds=None, stop=None, max_steps: int = 200, tol: float = 1e-7,
             record=None, on_event: str = "flag", name: str = "model", ea=None, precision: str = FACTOR_PRECISION,
             threads: int | None = None, **options):
    """A monitored path of ``model``: ``control`` "load" (through ``load_factors``) or "arc-length"
    (from the arc length ``ds`` until ``stop(lam, x)``).  ``record(lam, x)`` after every converged
    state; ``precision`` of the tracked factor; ``threads`` of the kernels and solvers (None: the
    policy of the module docstring).  Returns (Path, stability record of
    :class:`continuum.monitor.PathMonitor` with the tangent's negative eigenvalue counts
    (:class:`~.tangent_monitor.HmpsStability`), statistics)."""
    with _threads(model, threads), solver_threads():
        hp = HmpsPath(model, ea, precision=precision)
        exact = lambda u, b: hp.solve(u, b[:, None], MONITOR_ACCEPT)[:, 0]
        st = HmpsStability(model, exact, hp.factor, ea, accept=MONITOR_ACCEPT)
        mon = PathMonitor(st.lowest, lambda u: hp.solve(u, hp.load[:, None])[:, 0], control, on_event, name)

        def on_step(lam, x):
            mon(lam, x)
            if record is not None:
                record(lam, x)
        try:
            if control == "load":
                path = load_control(hp.problem(), np.zeros(3 * model.n), load_factors, tol, on_step=on_step)
            else:
                path = arc_length(hp.problem(), np.zeros(3 * model.n), ds, stop, max_steps, tol, on_step=on_step,
                                  **options)
        finally:
            hp.release()
            st.release()
    stats = {"eigen_applications": list(st.applications), "factor_definite": list(st.definite),
             "monitor_shifts": list(st.shifts), "krylov_iterations": int(sum(hp.krylov_iterations)),
             "tangent_solves": len(hp.krylov_iterations),
             "factorizations": hp.factor.tracked, "kept_factor": hp.factor.kept,
             "residual_evaluations": hp.eq.evaluations, **path.stats()}
    out = mon.record()
    out["negative_eigenvalues"] = list(st.negative)
    return path, out, stats
