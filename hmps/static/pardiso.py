"""A thin MKL PARDISO wrapper (the ``mkl_rt`` that :mod:`pypardiso` loads) for the symmetric
tangents: analysis once, numerical factorization per matrix, solves with many right-hand sides.

Unlike :class:`pypardiso.PyPardisoSolver` it keeps the phases apart (11 analysis, 22
factorization, 33 solve), passes the CSR arrays zero-based (``iparm[34] = 1``: no per-call
copies of the index arrays, no hashing of the matrix), takes a user ordering and reports the
factor's size, flops and memory (``iparm[14..18]``)::

    P = Pardiso(mtype=2, single=True)     # 2: SPD (Cholesky), -2: symmetric indefinite
    P.set_permutation(perm)               # optional fill-reducing order (else METIS)
    P.analyse(indptr, indices, n)         # upper triangle, sorted columns
    P.factorize(data)                     # values on the analysed pattern
    x = P.solve(b)                        # b (n,) or (n, k)
    P.free()                              # release the factor (also on garbage collection)

Single precision (``iparm[27] = 1``) wants float32 values and right-hand sides (float64 input
gives error -4, which looks like an indefinite matrix but is not); handled here.  MKL runs
with MKL's thread count: the static solvers hold it at Numba's (:func:`hmps.static.threads.solver_threads`).
32-bit indices only (``pardiso``, not ``pardiso_64``): at most 2^31 matrix entries.
"""
import ctypes
import time

import numpy as np

_LIB = None


def available() -> bool:
    """True if MKL PARDISO can be loaded (pypardiso installed and its mkl_rt found)."""
    try:
        _lib()
        return True
    except Exception:
        return False


def _lib():
    global _LIB
    if _LIB is None:
        import pypardiso
        lib = pypardiso.PyPardisoSolver().libmkl
        f = lib.pardiso
        P = ctypes.POINTER
        i32 = ctypes.c_int32
        f.argtypes = [P(ctypes.c_int64), P(i32), P(i32), P(i32), P(i32), P(i32), ctypes.c_void_p,
                      ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, P(i32), P(i32), P(i32),
                      ctypes.c_void_p, ctypes.c_void_p, P(i32)]
        f.restype = None
        _LIB = lib
    return _LIB


class PardisoError(RuntimeError):
    """A non-zero PARDISO error code (-4: zero or negative pivot in a Cholesky)."""

    def __init__(self, code, phase):
        super().__init__(f"PARDISO error {code} in phase {phase}")
        self.code = code
        self.phase = phase


class Pardiso:
    """One PARDISO handle: ``mtype`` 2 (SPD) or -2 (symmetric indefinite, Bunch-Kaufman);
    ``single``: factor in single precision (half the memory; for a preconditioner);
    ``ordering``: 0 minimum degree, 2 METIS (replaced by :meth:`set_permutation`)."""

    def __init__(self, mtype=2, single=False, ordering=2, msglvl=0):
        if mtype not in (2, -2):
            raise ValueError(f"mtype must be 2 or -2, got {mtype!r}")
        self.lib = _lib()
        self.pt = np.zeros(64, np.int64)
        self.iparm = np.zeros(64, np.int32)
        ip = self.iparm
        ip[0] = 1    # no solver defaults
        ip[1] = ordering
        ip[7] = 0    # no iterative refinement
        ip[9] = 8    # pivot perturbation 1e-8
        ip[17] = -1  # report nnz(L)
        ip[18] = -1  # report Mflop of the factorization
        ip[20] = 1   # Bunch-Kaufman pivoting (mtype -2)
        ip[27] = 1 if single else 0
        ip[34] = 1   # zero-based indices
        self.mtype = int(mtype)
        self.single = bool(single)
        self.dtype = np.float32 if single else np.float64
        self.msglvl = int(msglvl)
        self.n = 0
        self.perm = None
        self._keep = None
        self.data = None
        self._analysed = False
        self.info = {"mtype": self.mtype, "single_precision": self.single,
                     "ordering": {0: "minimum degree", 2: "metis", 3: "parallel metis"}.get(ordering, ordering),
                     "factorizations": 0, "solves": 0}

    def set_permutation(self, perm):
        """A user fill-reducing ordering (``iparm[4] = 1``), zero-based, before :meth:`analyse`."""
        self.perm = np.ascontiguousarray(perm, np.int32)
        self.iparm[4] = 1
        self.info["ordering"] = "user"

    def _call(self, phase, data, b=None, x=None, nrhs=1):
        err = ctypes.c_int32(0)
        i32 = ctypes.c_int32
        indptr, indices = self._keep
        self.lib.pardiso(self.pt.ctypes.data_as(ctypes.POINTER(ctypes.c_int64)), ctypes.byref(i32(1)),
                         ctypes.byref(i32(1)), ctypes.byref(i32(self.mtype)), ctypes.byref(i32(phase)),
                         ctypes.byref(i32(self.n)),
                         data.ctypes.data if data is not None else None,
                         indptr.ctypes.data, indices.ctypes.data,
                         self.perm.ctypes.data if self.perm is not None else None,
                         ctypes.byref(i32(nrhs)),
                         self.iparm.ctypes.data_as(ctypes.POINTER(ctypes.c_int32)),
                         ctypes.byref(i32(self.msglvl)),
                         b.ctypes.data if b is not None else None,
                         x.ctypes.data if x is not None else None, ctypes.byref(err))
        if err.value != 0:
            raise PardisoError(err.value, phase)

    def analyse(self, indptr, indices, n):
        """Symbolic analysis (reordering, fill) of the upper-triangle CSR pattern."""
        if len(indices) >= 2 ** 31:
            raise ValueError("the 32-bit PARDISO interface takes at most 2^31 matrix entries")
        t0 = time.perf_counter()
        self._keep = (np.ascontiguousarray(indptr, np.int32), np.ascontiguousarray(indices, np.int32))
        self.n = int(n)
        self._call(11, np.zeros(len(indices), self.dtype))
        self._analysed = True
        ip = self.iparm
        self.info.update(analysis_s=time.perf_counter() - t0, n=self.n, nnz_matrix=int(len(indices)),
                         nnz_factor_predicted=int(ip[17]), gflop_predicted=float(ip[18]) / 1e3,
                         analysis_peak_mb=float(ip[14]) / 1024, permanent_mb=float(ip[15]) / 1024,
                         factor_solve_mb_predicted=float(ip[16]) / 1024)
        return self

    def factorize(self, data):
        """Numerical factorization of the values ``data`` on the analysed pattern."""
        if not self._analysed:
            raise RuntimeError("PARDISO: analyse before factorize")
        t0 = time.perf_counter()
        self.data = np.ascontiguousarray(data, self.dtype)
        self._call(22, self.data)
        ip = self.iparm
        self.info.update(factor_s=time.perf_counter() - t0, nnz_factor=int(ip[17]), gflop=float(ip[18]) / 1e3,
                         factor_mb=float(ip[16]) / 1024,
                         peak_mb=float(max(ip[14], ip[15] + ip[16])) / 1024,
                         fill_ratio=float(ip[17]) / max(1, self._keep[1].size),
                         perturbed_pivots=int(ip[13]), negative_eigenvalues=int(ip[22]),
                         factorizations=self.info["factorizations"] + 1)
        return self

    def solve(self, b):
        """``A^-1 b`` for ``b`` of shape (n,) or (n, k) (float64 out)."""
        b = np.asarray(b)
        shape = b.shape
        B = np.asfortranarray(b.reshape(self.n, -1), dtype=self.dtype)
        X = np.empty_like(B, order="F")
        self._call(33, self.data, B, X, nrhs=B.shape[1])
        self.info["solves"] += B.shape[1]
        return X.reshape(shape).astype(np.float64, copy=False)

    def free(self):
        """Release PARDISO's memory for this handle (phase -1)."""
        if self._analysed:
            self._analysed = False
            try:
                self._call(-1, None)
            except PardisoError:
                pass
        self.data = None

    def __del__(self):
        try:
            self.free()
        except Exception:
            pass
