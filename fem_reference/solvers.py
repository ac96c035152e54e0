"""Linear-system solvers of the FEM reference, with a mandatory residual check.

This module owns the factorizations and iterative solves (not the assembly: :mod:`.assembly`;
not the order: :mod:`.ordering`).  Two interfaces:

* :class:`ReducedSolver`, one per model and method (created and kept on the model by
  :func:`fem_reference.linear.reduced_solver`): it holds the model's
  :class:`~.assembly.ReducedPattern` (upper 3x3-block CSR of the free part in
  nested-dissection order, with the element gather map) and the factorization state.
  A Newton iteration calls :meth:`ReducedSolver.factorize` (new values on the same
  pattern) and :meth:`ReducedSolver.solve`.  Backends:

  - ``pardiso`` (method ``direct``): Intel MKL PARDISO through its C interface (the
    ``libmkl_rt`` that pypardiso locates), real SPD (``mtype = 2``, Cholesky) on the
    upper block triangle as BSR (``iparm[36] = 3``) with the identity as user
    permutation (the matrix is assembled already in nested-dissection order).  What is
    done once per model: the symbolic analysis (phase 11), reused by every later numerical
    factorization (phase 22) and solve (phase 33) -- across Newton iterations, load steps,
    cut-backs and the linear solve of the same model (``stats["analyses"]`` and the class
    counter ``Pardiso.analyses`` count them; the tests check one per Newton solve).  A
    tangent that is not positive definite (error -4) switches the handle to symmetric
    indefinite (``mtype = -2``, Bunch-Kaufman, pivot perturbation 1e-8; one more analysis).
    Memory: the numerical factor is freed at the end of every ``solve_linear`` /
    ``solve_svk`` (phase 0, :meth:`ReducedSolver.release_factor`; the analysis is kept),
    everything when the solver is garbage collected with its model (``weakref.finalize``,
    phase -1) or by :meth:`ReducedSolver.close`.
  - ``superlu`` (fallback of ``direct`` when pypardiso / MKL cannot be loaded, with a
    RuntimeWarning saying so): SciPy SuperLU without pivoting on the same permuted matrix
    (built from the block data; no ordering recomputed, no ``A[p][:, p]``).
  - ``amg`` (method ``amg``): CG preconditioned by pyamg smoothed aggregation with the six
    rigid-body modes as near-null space, on the free-dof matrix.  The hierarchy is kept
    and reused as the preconditioner of the next matrices (the tangents of a Newton
    solve) while CG needs at most ``AMG_REUSE_FACTOR`` times the iterations of a fresh
    hierarchy (plus 5); beyond that, or if the kept one fails, it is rebuilt.  Excellent
    for Hex1, unreliable for quadratic elements (reference-notes), hence ``auto`` uses it
    only for large degree-1 systems.

* :func:`solve`: one system ``A x = b`` given as a full SciPy matrix (the former
  interface): ``direct`` PARDISO one-shot (SuperLU without MKL), ``superlu`` the former
  SuperLU path (kept as the reference of the tests and of
  ``benchmarks/fem_linear_algebra.py``), ``amg`` AMG-CG.

Whatever the method, the true relative residual ``|b - A x| / |b|`` is computed after
the solve (after up to ``REFINEMENT_STEPS`` steps of iterative refinement for the direct
methods); if it exceeds ``rtol`` the solve raises :class:`NotConvergedError` -- an
iterative solve that stopped short (seen: an 8 % low tip deflection) is never returned.

Threads.  PARDISO runs on MKL's OpenMP threads; the count of each call is
:func:`solver_threads`: 1 for systems below ``SMALL_SYSTEM`` unknowns; else the
environment variable ``FEM_REFERENCE_THREADS`` if set; else 1 inside a worker process
(``multiprocessing.parent_process()`` is not None: the studies' process pools and local
Dask workers run one case per core); else MKL's current maximum (``mkl_get_max_threads``:
the physical cores, or ``MKL_NUM_THREADS`` / ``OMP_NUM_THREADS``, or a
``threadpoolctl.threadpool_limits`` in force).  It is applied per call with
``mkl_set_num_threads_local`` and restored afterwards, so MKL's global setting is left as
it was.

Measured (``reports/benchmarks/fem_linear_algebra.json``; 2-core Xeon shared with other
jobs): HexS2 cantilever, 58,752 free dofs, one thread: analysis 0.06 s (BSR; 0.4-0.5 s on
the scalar CSR, 1.1-1.4 s with PARDISO's METIS), factorization 1.4-2.2 s (43.7 GFlop),
solve with the residual check 0.07-0.2 s; SuperLU on the same order 10 s unloaded (old
path), 11-22 s on the loaded machine.
"""
from __future__ import annotations

import ctypes
import multiprocessing
import os
import time
import warnings
import weakref
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numba import njit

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

METHODS = ("auto", "direct", "amg", "superlu")

REFINEMENT_STEPS = 3
"""Maximum iterative-refinement steps after a direct solve (each costs one triangular solve)."""

AMG_REUSE_FACTOR = 2.0
"""A kept AMG hierarchy is reused while CG needs at most this many times the iterations of
the solve with the fresh hierarchy (plus 5)."""

THREADS_ENV = "FEM_REFERENCE_THREADS"


@dataclass
class SolveInfo:
    """How a linear solve went: method, unknowns, iterations, relative residual, wall time [s].

    ``backend`` is ``pardiso``, ``superlu`` or ``amg``; ``factor_time`` the analysis and
    factorization (or AMG set-up) time included in ``wall_time`` when done for this solve.
    """

    method: str
    n: int
    iterations: int  # CG iterations, or refinement steps after a direct solve
    residual: float
    wall_time: float
    backend: str = ""
    factor_time: float = 0.0


# --------------------------------------------------------------------------- MKL PARDISO

_MKL = {}


def mkl_library():
    """The MKL runtime (ctypes CDLL) that pypardiso locates; ImportError if there is none."""
    if "lib" not in _MKL:
        try:
            from pypardiso.pardiso_wrapper import PyPardisoSolver

            lib = PyPardisoSolver().libmkl
            lib.pardiso.restype = None
            lib.MKL_Set_Num_Threads_Local.restype = ctypes.c_int
            lib.MKL_Set_Num_Threads_Local.argtypes = [ctypes.c_int]
            lib.MKL_Get_Max_Threads.restype = ctypes.c_int
            _MKL["lib"] = lib
        except Exception as exc:  # ImportError, OSError (no libmkl_rt), AttributeError
            _MKL["lib"] = None
            _MKL["error"] = f"{type(exc).__name__}: {exc}"
    if _MKL["lib"] is None:
        raise ImportError(f"MKL PARDISO is not available ({_MKL['error']})")
    return _MKL["lib"]


def pardiso_available() -> bool:
    """True if MKL PARDISO can be used."""
    try:
        mkl_library()
        return True
    except ImportError:
        return False


SMALL_SYSTEM = 20_000
"""Below this many unknowns PARDISO runs on one thread whatever the policy (a 2k-dof
factorization took 50 ms on 2 threads against 6 ms on one: thread start-up dominates)."""


def solver_threads(n: int | None = None) -> int:
    """Threads for a PARDISO call on ``n`` unknowns (policy in the module docstring)."""
    if n is not None and n < SMALL_SYSTEM:
        return 1
    env = os.environ.get(THREADS_ENV)
    if env:
        try:
            return max(1, int(env))
        except ValueError:
            raise InputError(THREADS_ENV, f"must be a positive integer, got {env!r}") from None
    if multiprocessing.parent_process() is not None:
        return 1
    try:
        return max(1, int(mkl_library().MKL_Get_Max_Threads()))
    except ImportError:
        return 1


_BLAS = {}


@contextmanager
def single_threaded_blas():
    """Limit NumPy's / SciPy's OpenBLAS to one thread for the duration (threadpoolctl; a no-op
    without it).  The FEM solves use BLAS only for batched products of small element matrices
    and vector operations, which gain nothing from threads, while on the shared 2-core
    machine OpenBLAS's thread hand-offs doubled their wall time (finest Fig. 5 elastica mesh,
    same run: internal forces 4.4 -> 2.2 s, solves 3.3 -> 1.6 s, whole solve 31 -> 20-31 s).
    MKL (PARDISO) is not touched: its threads follow :func:`solver_threads`."""
    if "ctl" not in _BLAS:
        try:
            from threadpoolctl import ThreadpoolController

            ctl = ThreadpoolController().select(internal_api="openblas")
            _BLAS["ctl"] = ctl if ctl.lib_controllers else None
        except Exception:  # threadpoolctl missing or unable to inspect the process
            _BLAS["ctl"] = None
    if _BLAS["ctl"] is None:
        yield
        return
    with _BLAS["ctl"].limit(limits=1):
        yield


PARDISO_ERRORS = {
    -1: "input inconsistent", -2: "not enough memory", -3: "reordering problem",
    -4: "zero or negative pivot (matrix not positive definite / singular)",
    -5: "unclassified (internal) error", -6: "reordering failed", -7: "diagonal matrix is singular",
    -8: "32-bit integer overflow", -9: "not enough memory for out-of-core", -10: "error opening OOC files",
    -11: "read/write error with OOC files", -12: "pardiso_64 called from 32-bit library",
}


class PardisoError(RuntimeError):
    """A PARDISO phase returned a non-zero error code."""

    def __init__(self, phase: int, code: int):
        self.phase, self.code = phase, code
        super().__init__(f"PARDISO phase {phase} failed with error {code}: {PARDISO_ERRORS.get(code, 'unknown')}")


_I32P = ctypes.POINTER(ctypes.c_int32)
_F64P = ctypes.POINTER(ctypes.c_double)
_I64P = ctypes.POINTER(ctypes.c_int64)


def _pardiso_call(lib, pt, mtype, phase, n, data, ia, ja, perm, iparm, b, x):
    err = ctypes.c_int32(0)
    one = ctypes.c_int32(1)
    lib.pardiso(pt.ctypes.data_as(_I64P), ctypes.byref(one), ctypes.byref(one),
                ctypes.byref(ctypes.c_int32(mtype)), ctypes.byref(ctypes.c_int32(phase)),
                ctypes.byref(ctypes.c_int32(n)), data.ctypes.data_as(_F64P), ia.ctypes.data_as(_I32P),
                ja.ctypes.data_as(_I32P), perm.ctypes.data_as(_I32P), ctypes.byref(one),
                iparm.ctypes.data_as(_I32P), ctypes.byref(ctypes.c_int32(0)), b.ctypes.data_as(_F64P),
                x.ctypes.data_as(_F64P), ctypes.byref(err))
    return err.value


def _pardiso_release(lib, pt, mtype, iparm):
    """Phase -1: release all PARDISO memory of handle ``pt`` (safe to call twice)."""
    if not np.any(pt):
        return
    z = np.zeros(1)
    zi = np.zeros(2, np.int32)
    _pardiso_call(lib, pt, int(mtype[0]), -1, 1, z, zi, zi, zi, iparm, z, z)
    pt[:] = 0


class Pardiso:
    """One MKL PARDISO handle for a fixed upper-triangular CSR pattern (zero-based int32).

    ``block`` > 1: the pattern is of ``block`` x ``block`` blocks (BSR, row-major blocks,
    diagonal blocks full; ``iparm[36]``).  ``perm`` is the fill-reducing order of the
    (block) rows (``iparm[4] = 1``; perm[k] = the row that becomes row k); None lets PARDISO
    run METIS.  ``Pardiso.analyses`` counts symbolic analyses over all handles (the tests
    check that a Newton solve does one).
    """

    analyses = 0

    def __init__(self, indptr: np.ndarray, indices: np.ndarray, perm: np.ndarray | None = None, mtype: int = 2,
                 threads: int | None = None, block: int = 1):
        self.lib = mkl_library()
        self.n = indptr.size - 1  # (block) rows
        self.size = self.n * block  # unknowns
        self.ia = np.ascontiguousarray(indptr, dtype=np.int32)
        self.ja = np.ascontiguousarray(indices, dtype=np.int32)
        self.perm = np.zeros(self.n, np.int32) if perm is None else np.ascontiguousarray(perm, dtype=np.int32)
        self.pt = np.zeros(64, np.int64)
        self.mtype = np.array([mtype], np.int32)  # mutable: read by the finalizer
        self.iparm = np.zeros(64, np.int32)
        ip = self.iparm
        ip[0] = 1  # no solver defaults: the values below
        ip[1] = 2  # METIS (used only without a user permutation)
        ip[4] = 0 if perm is None else 1  # user fill-reducing permutation
        ip[7] = 0  # no internal iterative refinement: done outside with the true residual
        ip[9] = 8  # pivot perturbation 1e-8 (symmetric indefinite only)
        ip[17] = -1  # report the number of factor entries
        ip[20] = 1  # Bunch-Kaufman pivoting (symmetric indefinite only)
        ip[34] = 1  # zero-based indexing
        ip[36] = block if block > 1 else 0  # BSR with block x block blocks
        self.threads = threads
        self.analysed = False
        self.factorized = False
        self._finalizer = weakref.finalize(self, _pardiso_release, self.lib, self.pt, self.mtype, self.iparm)
        self._work = np.zeros(self.size)  # b and x of the phases without a right-hand side

    @property
    def factor_entries(self) -> int:
        """Entries of the factor (after an analysis)."""
        return int(self.iparm[17])

    def _run(self, phase, data, b=None, x=None):
        nth = self.threads or solver_threads(self.size)
        prev = self.lib.MKL_Set_Num_Threads_Local(nth)
        try:
            b = self._work if b is None else b
            x = self._work if x is None else x
            code = _pardiso_call(self.lib, self.pt, int(self.mtype[0]), phase, self.n, data, self.ia, self.ja,
                                 self.perm, self.iparm, b, x)
        finally:
            self.lib.MKL_Set_Num_Threads_Local(prev)
        if code != 0:
            raise PardisoError(phase, code)

    def analyse(self, data: np.ndarray) -> None:
        """Phase 11: ordering (or the user permutation) and symbolic factorization."""
        self._run(11, data)
        self.analysed = True
        self.factorized = False
        Pardiso.analyses += 1

    def factorize(self, data: np.ndarray) -> None:
        """Phase 22: numerical factorization of new values on the analysed pattern.

        A zero/negative pivot under ``mtype = 2`` switches to ``mtype = -2`` (new analysis)."""
        if not self.analysed:
            self.analyse(data)
        try:
            self._run(22, data)
        except PardisoError as exc:
            if exc.code != -4 or self.mtype[0] != 2:
                raise
            self.release()
            self.mtype[0] = -2
            self.analyse(data)
            self._run(22, data)
        self.factorized = True

    def solve(self, data: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Phase 33: forward and backward substitution with the current factor."""
        b = np.ascontiguousarray(b, dtype=np.float64)
        x = np.zeros_like(b)
        self._run(33, data, b, x)
        return x

    def release_factor(self) -> None:
        """Phase 0: free the numerical factor; the analysis is kept for the next factorization."""
        if self.factorized:
            self._run(0, self._work)
            self.factorized = False

    def release(self) -> None:
        """Phase -1: free all PARDISO memory of this handle (a later factorization re-analyses)."""
        _pardiso_release(self.lib, self.pt, self.mtype, self.iparm)
        self.analysed = self.factorized = False


@njit(cache=True)
def _sym_upper_bsr_matvec(indptr, indices, data, x):
    """y = A x for the symmetric A stored as its upper 3x3-block triangle (diagonal blocks full, first)."""
    nb = indptr.size - 1
    y = np.zeros(3 * nb)
    for P in range(nb):
        x0, x1, x2 = x[3 * P], x[3 * P + 1], x[3 * P + 2]
        a0 = a1 = a2 = 0.0
        for j in range(indptr[P], indptr[P + 1]):
            Q = indices[j]
            d = 9 * j
            b00, b01, b02 = data[d], data[d + 1], data[d + 2]
            b10, b11, b12 = data[d + 3], data[d + 4], data[d + 5]
            b20, b21, b22 = data[d + 6], data[d + 7], data[d + 8]
            q0, q1, q2 = x[3 * Q], x[3 * Q + 1], x[3 * Q + 2]
            a0 += b00 * q0 + b01 * q1 + b02 * q2
            a1 += b10 * q0 + b11 * q1 + b12 * q2
            a2 += b20 * q0 + b21 * q1 + b22 * q2
            if Q != P:
                y[3 * Q] += b00 * x0 + b10 * x1 + b20 * x2
                y[3 * Q + 1] += b01 * x0 + b11 * x1 + b21 * x2
                y[3 * Q + 2] += b02 * x0 + b12 * x1 + b22 * x2
        y[3 * P] += a0
        y[3 * P + 1] += a1
        y[3 * P + 2] += a2
    return y


# --------------------------------------------------------------------------- per-model solver

_FALLBACK_WARNED = []


def _warn_fallback():
    if not _FALLBACK_WARNED:
        _FALLBACK_WARNED.append(True)
        try:
            mkl_library()
        except ImportError as exc:
            warnings.warn(f"fem_reference: {exc}; the direct solver falls back to SciPy SuperLU (single-threaded, "
                          "about 5x slower on a 57k-dof HexS2 system). Install pypardiso (Intel MKL) for speed.",
                          RuntimeWarning, stacklevel=3)


class ReducedSolver:
    """Factorization state of the reduced systems of one model (see the module docstring).

    Vectors in and out are free-dof vectors in the natural order of ``pattern.free``.
    ``stats`` counts analyses, factorizations, solves and AMG set-ups and sums their times [s]
    (``factorization_s`` excludes ``analysis_s``; for AMG it is the hierarchy set-up).
    """

    def __init__(self, pattern, method: str = "direct", near_nullspace: np.ndarray | None = None,
                 threads: int | None = None):
        if method not in ("direct", "amg"):
            raise InputError("method", f"a reduced solver is 'direct' or 'amg', got {method!r}")
        self.pattern = pattern
        self.method = method
        self.threads = threads
        if method == "amg":
            self.backend = "amg"
        elif pardiso_available():
            self.backend = "pardiso"
        else:
            _warn_fallback()
            self.backend = "superlu"
        self.near_nullspace = near_nullspace
        self.data = None
        self._pardiso = None
        self._lu = None
        self._ml = None
        self._ml_fresh = True
        self._ml_iterations = None
        self._free_matrix = None
        self.stats = {"analyses": 0, "factorizations": 0, "solves": 0, "amg_setups": 0,
                      "analysis_s": 0.0, "factorization_s": 0.0, "solve_s": 0.0}

    # -- factorization
    def factorize(self, data: np.ndarray) -> None:
        """New matrix values (block data of the pattern, length nnz) on the same pattern."""
        t0 = time.perf_counter()
        self.data = data
        self._free_matrix = None
        p = self.pattern
        if self.backend == "pardiso":
            if self._pardiso is None:
                self._pardiso = Pardiso(p.indptr, p.indices, np.arange(p.nb, dtype=np.int32), 2, self.threads,
                                        p.block)
            before = Pardiso.analyses
            try:
                if not self._pardiso.analysed:
                    self._pardiso.analyse(data)
                    t_an = time.perf_counter() - t0
                    self.stats["analysis_s"] += t_an
                    t0 += t_an  # the factorization time excludes the analysis
                self._pardiso.factorize(data)
            except PardisoError as exc:
                raise NotConvergedError(f"direct solve failed ({exc}); do the supports remove all rigid-body "
                                        "modes?") from exc
            finally:
                self.stats["analyses"] += Pardiso.analyses - before
        elif self.backend == "superlu":
            try:
                self._lu = spla.splu(p.full(data).tocsc(), permc_spec="NATURAL", diag_pivot_thresh=0.0,
                                     options={"SymmetricMode": True})
            except RuntimeError as exc:  # "Factor is exactly singular"
                raise NotConvergedError(f"direct solve failed ({exc}); do the supports remove all "
                                        "rigid-body modes?") from exc
        else:  # amg: the hierarchy is (re)built lazily by solve()
            self._ml_fresh = False
        self.stats["factorizations"] += 1
        self.stats["factorization_s"] += time.perf_counter() - t0

    def free_matrix(self) -> sp.csr_matrix:
        """The current matrix on the free dofs (natural order, both triangles, CSR)."""
        if self._free_matrix is None:
            r = self.pattern.rpos
            self._free_matrix = self.pattern.full(self.data)[r][:, r].tocsr()
        return self._free_matrix

    def matvec(self, y: np.ndarray) -> np.ndarray:
        """Current matrix times a reduced-order vector."""
        p = self.pattern
        return _sym_upper_bsr_matvec(p.indptr, p.indices, self.data, y)

    def _direct_apply(self, r):
        if self.backend == "pardiso":
            return self._pardiso.solve(self.data, r)
        return self._lu.solve(r)

    # -- solve
    def solve(self, b_free: np.ndarray, rtol: float = DEFAULT_RTOL, maxiter: int = 2000):
        """Solve with the current matrix; returns ``(x_free, SolveInfo)``; NotConvergedError
        if the true relative residual exceeds ``rtol``."""
        if self.data is None:
            raise RuntimeError("ReducedSolver.solve before factorize")
        t0 = time.perf_counter()
        b_free = np.asarray(b_free, dtype=float)
        n = b_free.size
        bnorm = float(np.linalg.norm(b_free))
        if bnorm == 0.0:
            return np.zeros(n), SolveInfo(self.method, n, 0, 0.0, 0.0, self.backend)
        setup = 0.0
        if self.backend == "amg":
            x, its, setup = self._amg_solve(b_free, rtol, maxiter)
            rnorm = float(np.linalg.norm(b_free - self.free_matrix() @ x))
        else:
            b = self.pattern.to_reduced(b_free)
            y = self._direct_apply(b)
            if not np.all(np.isfinite(y)):
                raise NotConvergedError("direct solve produced non-finite values (singular matrix?)")
            its = 0
            while True:
                r = b - self.matvec(y)
                rnorm = float(np.linalg.norm(r))
                if rnorm <= rtol * bnorm or its >= REFINEMENT_STEPS:
                    break
                y += self._direct_apply(r)
                its += 1
            x = self.pattern.from_reduced(y)
        residual = rnorm / bnorm
        wall = time.perf_counter() - t0
        self.stats["solves"] += 1
        self.stats["solve_s"] += wall - setup
        self.stats["factorization_s"] += setup
        info = SolveInfo(self.method, n, its, residual, wall, self.backend, setup)
        if not np.isfinite(residual) or residual > rtol:
            raise NotConvergedError(f"{self.method} solve reached relative residual {residual:.3e} > rtol "
                                    f"{rtol:.1e} after {its} iterations", stats=info)
        return x, info

    def _amg_build(self):
        import pyamg

        t0 = time.perf_counter()
        self._ml = pyamg.smoothed_aggregation_solver(self.free_matrix(), B=self.near_nullspace,
                                                     symmetry="hermitian", max_coarse=500)
        self._ml_fresh = True
        self.stats["amg_setups"] += 1
        return time.perf_counter() - t0

    def _amg_cg(self, b, rtol, maxiter):
        from pyamg.krylov import cg

        res = []
        x, _ = cg(self.free_matrix(), b, tol=0.1 * rtol, maxiter=maxiter, M=self._ml.aspreconditioner(),
                  residuals=res)
        return x, len(res) - 1

    def _amg_solve(self, b, rtol, maxiter):
        setup = 0.0
        if self._ml is not None and not self._ml_fresh:  # try the kept hierarchy on the new matrix
            cap = min(maxiter, int(AMG_REUSE_FACTOR * (self._ml_iterations or 0)) + 5)
            x, its = self._amg_cg(b, rtol, cap)
            if np.linalg.norm(b - self.free_matrix() @ x) <= rtol * np.linalg.norm(b):
                return x, its, setup
        if self._ml is None or not self._ml_fresh:
            setup = self._amg_build()
        x, its = self._amg_cg(b, rtol, maxiter)
        self._ml_iterations = its
        return x, its, setup

    # -- memory
    def release_factor(self) -> None:
        """Free the numerical factor (PARDISO keeps its analysis); the AMG hierarchy is kept."""
        if self._pardiso is not None:
            self._pardiso.release_factor()
        self._lu = None
        self._free_matrix = None
        self.data = None

    def close(self) -> None:
        """Free everything (also done when the solver is garbage collected)."""
        if self._pardiso is not None:
            self._pardiso.release()
            self._pardiso = None
        self._lu = self._ml = self._free_matrix = self.data = None


# --------------------------------------------------------------------------- one-shot interface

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


def _pardiso_factor(A, ordering):
    """One-shot PARDISO factor of the full symmetric matrix A (its upper triangle is used)."""
    U = sp.triu(A, format="csr")
    U.sort_indices()
    data = np.ascontiguousarray(U.data, dtype=np.float64)
    handle = Pardiso(U.indptr, U.indices, ordering)
    try:
        handle.factorize(data)
    except PardisoError as exc:
        handle.release()
        raise NotConvergedError(f"direct solve failed ({exc}); do the supports remove all rigid-body modes?") from exc
    return lambda r: handle.solve(data, r)


def _direct(A, b, rtol, ordering=None, backend="pardiso"):
    """Direct solve followed by iterative refinement until the relative residual <= rtol."""
    lu_solve = _pardiso_factor(A, ordering) if backend == "pardiso" else _factor(A, ordering)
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


def resolve_method(method: str, n: int, degree: int, has_nullspace: bool = True) -> str:
    """The concrete method (``direct``, ``amg`` or ``superlu``) for ``method`` on n unknowns."""
    if method not in METHODS:
        raise InputError("method", f"solver method must be one of {METHODS}, got {method!r}")
    if method == "auto":
        return "amg" if (degree == 1 and n > DIRECT_LIMIT and has_nullspace) else "direct"
    return method


def solve(A: sp.spmatrix, b: np.ndarray, method: str = "auto", rtol: float = DEFAULT_RTOL,
          near_nullspace: np.ndarray | None = None, degree: int = 1, maxiter: int = 2000,
          ordering: np.ndarray | None = None):
    """Solve ``A x = b`` (A symmetric positive definite, full); return ``(x, SolveInfo)``.

    ``degree`` is the element degree (selects the method under ``auto``);
    ``near_nullspace`` (n, 6) feeds AMG; ``ordering`` is a fill-reducing permutation for
    the direct solvers (``A[ordering][:, ordering]`` is factorized).  ``direct`` is PARDISO
    (SuperLU if MKL is missing), ``superlu`` the former SuperLU path.  Raises
    NotConvergedError if the relative residual exceeds ``rtol``.
    """
    n = A.shape[0]
    method = resolve_method(method, n, degree, near_nullspace is not None)
    t0 = time.perf_counter()
    bnorm = np.linalg.norm(b)
    backend = {"amg": "amg", "superlu": "superlu"}.get(method)
    if backend is None:
        backend = "pardiso" if pardiso_available() else "superlu"
        if backend == "superlu":
            _warn_fallback()
    if bnorm == 0.0:
        return np.zeros(n), SolveInfo(method, n, 0, 0.0, 0.0, backend)
    if method == "amg":
        x, its = _amg(A, b, rtol, near_nullspace, maxiter)
    else:
        x, its = _direct(A, b, rtol, ordering, backend)
    residual = float(np.linalg.norm(b - A @ x) / bnorm)
    info = SolveInfo(method, n, its, residual, time.perf_counter() - t0, backend)
    if not np.isfinite(residual) or residual > rtol:
        raise NotConvergedError(f"{method} solve reached relative residual {residual:.3e} > rtol {rtol:.1e} "
                                f"after {its} iterations", stats=info)
    return x, info
