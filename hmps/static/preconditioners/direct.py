"""Sparse direct Cholesky of the assembled HMPS tangent (MKL PARDISO) as the CG preconditioner.

:class:`TangentCholesky` assembles the tangent on the free DOFs (upper triangle,
:class:`hmps.static.assembly.TangentPattern`: pattern once, numeric fill per state), orders it
by :func:`band_permutation`, analyses it once and factorizes it (single precision by default:
half the memory and time, ~1e-7 accuracy, which costs a CG iteration or two).
:class:`PardisoPreconditioner` is the factor at u = 0 applied as the preconditioner of CG on
the exact matrix-free tangent, for every Newton iteration and load step; it is refactorized
at the current state only when CG stops converging fast with it (the policy of
:class:`~.base.Preconditioner`).  Measured (CPU s, 1 thread, benchmarks/static_solvers.py):
the u = 0 factor needs ~3 CG iterations a Newton iteration up to the full load of the
fixed-fixed beam, and refactorizing per load step or per Newton iteration costs more than it
saves (0.39 / 0.58 s against 0.29 s at 4 mm, 20 / 35 s against 6.9 s at 2 mm).

Singular tangents and mean constraints.  The free-DOF tangent K is singular when the held
DOFs leave rigid-body motions free (bodies held by mean-displacement constraints, or by
supports that leave an undriven motion free).  Those motions (an orthonormal basis N, at most
6) are pinned for the factorization only: ``sigma`` (the median diagonal) is added on
``len(N)`` anchor DOFs E chosen by pivoted QR of N, so ``K_a = K + sigma E E^T`` is SPD.  The
preconditioner is then the exact inverse of K on the constraint set ``C x = 0`` (C: the
mean constraints), by bordering: with ``W = [E, C^T]``, ``Y = K_a^-1 W`` (``len(N) + m``
solves per factorization) and ``S = W^T Y - diag(1/sigma on E, 0 on C)``::

    M r = Pi (K_a^-1 - Y S^+ Y^T) Pi r

(``Pi`` removes the rigid motions the constraints leave free: the gauge of a singular but
consistent problem; ``S^+`` by its eigenpairs).  CG (through the constraint projection of
:meth:`hmps.static.newton_krylov.Equilibrium.constrained`) then needs as few iterations as on
a clamped body, and its answer has no component along the free motions.

Memory is released by :meth:`PardisoPreconditioner.release` (the Newton solver calls it when
it ends).  The factor's size and memory are in ``info`` (``nnz_factor``, ``factor_mb``,
``pardiso_peak_mb``).
"""
import time

import numpy as np

from continuum.errors import InputError
from continuum.kinematics import free_rigid_modes
from linear_algebra.pardiso import Pardiso, PardisoError

from ..assembly import TangentPattern, model_data
from .base import Preconditioner


def band_permutation(model, pattern, axis=None) -> np.ndarray:
    """Lexicographic order of the pattern's DOFs with the body's longest lattice axis slowest
    (then the others, then the component): a band of ~4 lattice planes.  On the slender beams
    it has half the fill and a third of the flops of METIS (a reach-4 stencil makes every
    separator 4 planes thick anyway).  PARDISO's ``perm`` (position -> DOF)."""
    ijk = model.lattice.ijk
    f = pattern.global_dofs // 3
    c = pattern.global_dofs % 3
    order = list(np.argsort(model.shape, kind="stable"))  # fastest ... slowest
    if axis is not None:
        order.remove(axis)
        order.append(axis)
    keys = (c,) + tuple(ijk[f, a] for a in order)
    return np.lexsort(keys).astype(np.int32)


def band_estimate(model, axis=None) -> dict:
    """Predicted size of the band-ordered Cholesky: half-bandwidth ``w = 12 A`` DOFs (4 planes of
    3 A DOFs, A the largest plane normal to the longest axis), ``nnz = ndof w``, ``flops = ndof
    w^2``.  Checked against PARDISO on the 0.16 m beam: 0.81M / 0.24 Gflop (4 mm, measured
    0.79M / 0.235), 29M / 35 Gflop (2 mm: 26.7M / 31.8), 0.92G / 4.4 Tflop (1 mm: 0.89G / 4.2)."""
    ax = int(np.argmax(model.shape)) if axis is None else axis
    area = int(np.bincount(model.lattice.ijk[:, ax]).max())
    ndof = int((model.mask > 0).sum())
    w = min(12 * area, ndof)
    return {"axis": ax, "section": area, "ndof": ndof, "nnz_factor": float(ndof) * w,
            "gflop": float(ndof) * w * w / 1e9, "factor_mb_single": 4.0 * ndof * w / 2 ** 20}


def available_memory_mb() -> float:
    """MemAvailable of /proc/meminfo [MiB] (inf where unknown)."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) / 1024
    except OSError:
        pass
    return float("inf")


def anchor_dofs(model, pattern) -> tuple:
    """``(anchors, modes)``: rows of ``pattern`` to pin so that the free-DOF tangent at u = 0 is
    definite (one per rigid-body motion the held DOFs leave free; empty if none), by pivoted
    QR of the motions restricted to the free DOFs."""
    fixed = model.mask.ravel() == 0
    N = free_rigid_modes(model.X0, fixed)
    if N.shape[1] == 0:
        return np.zeros(0, np.int64), 0
    import scipy.linalg as sl
    Nf = N[pattern.global_dofs]
    _, _, piv = sl.qr(Nf.T, mode="economic", pivoting=True)
    return np.sort(piv[:N.shape[1]]).astype(np.int64), int(N.shape[1])


class TangentCholesky:
    """PARDISO Cholesky of the free-DOF tangent: pattern and analysis once, ``factorize(u)`` per state.

    ``precision``: "single" | "double"; ``ordering``: "band" (:func:`band_permutation`) or
    "metis"; ``memory_fraction``: refuse (InputError) a factor predicted to need more than
    this fraction of the available memory."""

    def __init__(self, model, ea=None, precision="single", ordering="band", memory_fraction=0.7):
        if precision not in ("single", "double"):
            raise InputError("precision", f"choose 'single' or 'double', got {precision!r}")
        if ordering not in ("band", "metis"):
            raise InputError("ordering", f"choose 'band' or 'metis', got {ordering!r}")
        t0 = time.perf_counter()
        c0 = time.process_time()
        self.model = model
        self.ea = model.ea if ea is None else ea
        self.pattern = TangentPattern(model, upper=True, data=model_data(model))
        p = self.pattern
        if p.ndof == 0:
            raise InputError("supports", "every degree of freedom is held: nothing to factorize")
        self.diag_pos = p.indptr[:-1].astype(np.int64)  # sorted upper rows start on the diagonal
        if not np.array_equal(p.indices[self.diag_pos], np.arange(p.ndof)):
            raise RuntimeError("tangent pattern: a row does not start on its diagonal")
        self.anchors, self.free_modes = anchor_dofs(model, p)
        self.sigma = 0.0
        self.single = precision == "single"
        self.solver = Pardiso(mtype=2, single=self.single, ordering=2)
        if ordering == "band":
            self.solver.set_permutation(band_permutation(model, p))
        t1 = time.perf_counter()
        self.solver.analyse(p.indptr, p.indices, p.ndof)
        si = self.solver.info
        need = si["permanent_mb"] + si["factor_solve_mb_predicted"]
        avail = available_memory_mb()
        if need > memory_fraction * avail:
            self.solver.free()
            raise InputError("preconditioner", f"the PARDISO factor needs ~{need:.0f} MB, more than "
                                               f"{memory_fraction:g} of the {avail:.0f} MB available")
        self.free = p.global_dofs
        self.n3 = 3 * model.n
        self.info = {"precision": precision, "ordering": ordering, "ndof_free": p.ndof,
                     "nnz_matrix_upper": p.nnz, "matrix_mb": p.nbytes / 2 ** 20,
                     "symbolic_s": p.symbolic_time, "analysis_s": time.perf_counter() - t1,
                     "nnz_factor_predicted": si["nnz_factor_predicted"],
                     "factor_gflop_predicted": si["gflop_predicted"],
                     "pinned_rigid_modes": self.free_modes, "factorizations": 0,
                     "assembly_s": 0.0, "factor_s": 0.0}
        self.info["setup_s"] = time.perf_counter() - t0
        self.info["setup_cpu_s"] = time.process_time() - c0

    def factorize(self, u=None, diagonal=None, indefinite=False):
        """Assemble at the state ``u`` (flat 3n or (n, 3); None: zero), add ``diagonal`` (one value per
        free DOF, e.g. ``-sigma M``) and factorize.  Raises :class:`~linear_algebra.pardiso.PardisoError`
        (-4) if the matrix is not definite, unless ``indefinite`` (the handle then turns Bunch-Kaufman
        for good, and ``negative`` counts the negative pivots: 0 for a definite matrix)."""
        t0 = time.perf_counter()
        data = self.pattern.fill(None if u is None else np.reshape(u, (-1, 3)), self.ea)
        if self.anchors.size:
            if self.sigma == 0.0:
                self.sigma = float(np.median(data[self.diag_pos]))
            data[self.diag_pos[self.anchors]] += self.sigma
        if diagonal is not None:
            data[self.diag_pos] += diagonal
        t1 = time.perf_counter()
        self.solver.factorize(data, indefinite_fallback=indefinite)  # keeps its own float32 / float64 copy
        self.negative = int(self.solver.iparm[22]) if self.solver.mtype[0] == -2 else 0
        del data
        t2 = time.perf_counter()
        si = self.solver.info
        self.info.update(factorizations=self.info["factorizations"] + 1,
                         assembly_s=self.info["assembly_s"] + (t1 - t0), factor_s=self.info["factor_s"] + (t2 - t1),
                         last_factor_s=t2 - t1, nnz_factor=si["nnz_factor"], fill_ratio=si["fill_ratio"],
                         factor_gflop=si["gflop"], factor_mb=si["factor_mb"], pardiso_peak_mb=si["peak_mb"],
                         perturbed_pivots=si["perturbed_pivots"])
        return self

    def solve(self, r):
        """``x`` (flat 3n, or (3n, k) for k right-hand sides) with ``x_free = K_ff^-1 r_free``
        and 0 on the fixed DOFs."""
        r = np.asarray(r, dtype=float)
        x = np.zeros(r.shape)
        x[self.free] = self.solver.solve(r[self.free])
        return x

    def release(self):
        self.solver.free()


class PardisoPreconditioner(Preconditioner):
    """The PARDISO Cholesky of the tangent at u = 0 as CG preconditioner, refactorized at the
    current state by the refresh policy (fixed DOFs: ``r / diag_fixed``)."""

    kind = "pardiso"
    rebuildable = True

    def __init__(self, model, ea=None, diag_fixed=1.0, u=None, precision="single", ordering="band",
                 refresh_its=30, refresh_ratio=3.0, max_refreshes=10):
        t0 = time.perf_counter()
        c0 = time.process_time()
        self.chol = TangentCholesky(model, ea=ea, precision=precision, ordering=ordering)
        self.chol.factorize(u)
        self.fixed = np.ones(3 * model.n, dtype=bool)
        self.fixed[self.chol.free] = False
        self.inv_fixed = 1.0 / diag_fixed
        super().__init__(None, dict(self.chol.info), refresh_its, refresh_ratio, max_refreshes)
        self._border_setup(model)
        self.info.update(preconditioner="pardiso", diag_fixed=diag_fixed,
                         setup_time=time.perf_counter() - t0, setup_cpu_time=time.process_time() - c0)
        self.rebuild_seconds = self.chol.info["last_factor_s"] + self.chol.pattern.fill_time

    def _border_setup(self, model):
        """W = [anchors, constraint rows^T] and the gauge basis Q (free rigid motions)."""
        n3 = 3 * model.n
        anchors = self.chol.free[self.chol.anchors]
        c_ptr, c_dof, c_w = model.constraint_arrays()
        m = len(c_ptr) - 1
        self.n_anchor = anchors.size
        if anchors.size + m == 0:
            self.W = None
            return
        W = np.zeros((n3, anchors.size + m))
        W[anchors, np.arange(anchors.size)] = 1.0
        for k in range(m):
            W[c_dof[c_ptr[k]:c_ptr[k + 1]], anchors.size + k] = c_w[c_ptr[k]:c_ptr[k + 1]]
        self.W = W
        Q = free_rigid_modes(model.X0, model.mask.ravel() == 0, model.constraint_matrix() if m else None)
        self.Q = Q if Q.shape[1] else None
        self._border()
        self.info.update(bordered=int(W.shape[1]), gauge_modes=0 if self.Q is None else int(Q.shape[1]))

    def _border(self):
        """Y = K_a^-1 W and S^+ for the current factor."""
        if self.W is None:
            return
        Y = self.chol.solve(self.W)
        S = self.W.T @ Y
        k = self.n_anchor
        if k:
            S[np.arange(k), np.arange(k)] -= 1.0 / self.chol.sigma
        S = 0.5 * (S + S.T)
        w, V = np.linalg.eigh(S)
        keep = np.abs(w) > 1e-10 * np.abs(w).max()
        self.Y = Y
        self.Sp = (V[:, keep] / w[keep]) @ V[:, keep].T

    def _gauge(self, x):
        if self.Q is not None:
            x = x - self.Q @ (self.Q.T @ x)
        return x

    def __call__(self, r):
        r = np.asarray(r, dtype=float)
        if self.W is None:
            x = self.chol.solve(r)
        else:
            rg = self._gauge(r)
            x = self.chol.solve(rg)
            x -= self.Y @ (self.Sp @ (self.Y.T @ rg))
            x = self._gauge(x)
        x[self.fixed] = self.inv_fixed * r[self.fixed]
        return x

    def rebuild(self, u):
        try:
            self.chol.factorize(u)
            ok = True
        except PardisoError as e:
            if e.code != -4:
                raise
            self.chol.factorize(None)  # not definite at u: back to the factor at u = 0
            ok = False
        self._border()
        return ok

    def release(self):
        self.chol.release()

    def statistics(self):
        out = super().statistics()
        out.update({k: v for k, v in self.chol.info.items() if k not in ("setup_s", "setup_cpu_s")})
        return out
