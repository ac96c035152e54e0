"""Preconditioners of the HMPS tangent for the Krylov solves of :mod:`hmps.static.newton_krylov`.

``build_preconditioner(model, kind)`` returns ``(apply, info)``: ``apply(r)`` approximates
``K^-1 r`` for the tangent with the fixed DOFs decoupled (``diag_fixed`` on their
diagonal), ``info`` the set-up figures.  Kinds (``preconditioner=``):


* ``"fem"``     smoothed-aggregation AMG (pyamg, rigid-body near-null space) of the Hex1
  stiffness on the particle lattice (:mod:`.lattice_fem`): cheap (27-point
  stencil), built once for all Newton steps;
* ``"tangent"`` the same AMG of the assembled HMPS tangent at u = 0
  (:func:`hmps.static.tangent.assemble_tangent`): sees the soft spurious modes, but the
  matrix has ~8x the entries, so its set-up and cycles cost more;
* ``"blockjacobi"`` the inverse 3x3 diagonal blocks of the HMPS tangent at u = 0 (exact,
  assembled-free, :func:`hmps.static.tangent.tangent_diagonal_blocks`): the fastest for the
  unstabilized method (E_a = 0) at every size measured, because it acts on the true
  operator and so sees its near-zero-energy (checkerboard) modes, which an FEM-based
  preconditioner treats as stiff;
* ``"twolevel"`` block Jacobi plus a Galerkin coarse space of trilinear hats every 4
  particles (:class:`.two_level.TwoLevel`): ~25 % fewer iterations than block
  Jacobi, ``3 C^3`` (375) tangent products of set-up;
* ``"l1jacobi"`` the l1 row sums of the tangent (the Gershgorin bound, assembled-free;
  a weak reference);
* ``"none"``;
* ``"auto"`` (default): ``"blockjacobi"``.  Measured on the 0.16 m cantilever at
  l0 = 4 mm (tol_res 1e-6, CG iterations / wall s, 1 thread): E_a/E = 0: block Jacobi
  1094 / 1.5, FEM-AMG 1987 / 6.3; 0.01: 394 / 0.35 vs 378 / 0.64; 0.1: 278 / 0.27 vs
  164 / 0.33; 1: 246 / 0.26 vs 74 / 0.22.  The stabilization removes the soft modes (the
  FEM-AMG then pays off in iterations), but a pyamg V-cycle costs several tangent
  products, so block Jacobi stays as fast or faster in wall time up to E_a ~ E.
"""
import time

import numpy as np

from continuum.errors import InputError

from .. import tangent as tg
from .amg import amg_preconditioner
from .block_jacobi import apply_blocks, block_jacobi_inverse
from .two_level import TwoLevel

PRECONDITIONERS = ("auto", "blockjacobi", "twolevel", "fem", "tangent", "l1jacobi", "none")


def default_diag_fixed(model, ea=None) -> float:
    """The value on the diagonal of a decoupled fixed DOF: the median diagonal of the free ones."""
    d = tg.tangent_diagonal_blocks(model, ea=ea)
    return float(np.median(np.einsum("ikk->ik", d)[model.mask > 0]))


def build_preconditioner(model, kind: str = "auto", ea=None, diag_fixed=None, amg_options=None):
    """``(apply, info)``: ``apply(r)`` approximates ``K^-1 r``; info has the set-up figures."""
    if kind not in PRECONDITIONERS:
        raise InputError("preconditioner", f"unknown {kind!r}; choose one of {PRECONDITIONERS}")
    t0 = time.perf_counter()
    mask = model.mask.ravel()
    if kind == "auto":
        kind = "blockjacobi"
    info = {"preconditioner": kind}
    if kind in ("blockjacobi", "twolevel"):
        diag_fixed = default_diag_fixed(model, ea) if diag_fixed is None else diag_fixed
        info["diag_fixed"] = diag_fixed
        fixed = (1.0 - mask) * diag_fixed
        if kind == "blockjacobi":
            Dinv = block_jacobi_inverse(model, None, ea, fixed)
            out = np.empty(mask.size)
            info["setup_time"] = time.perf_counter() - t0
            return (lambda r: apply_blocks(Dinv, r, out).copy()), info
        K0 = tg.TangentOperator(model, np.zeros((model.n, 3)), ea=ea, diag_fixed=diag_fixed)
        tl = TwoLevel(model, K0, stride=4, ea=ea)
        info.update(tl.info, setup_time=time.perf_counter() - t0, setup_products=K0.products)
        return tl, info
    if kind == "none":
        info["setup_time"] = 0.0
        return (lambda r: np.array(r, copy=True)), info
    if kind == "l1jacobi":
        d = tg.tangent_abs_row_sums(model, ea=ea).ravel()
        d = np.where(mask > 0, d, diag_fixed if diag_fixed else d.mean())
        info["setup_time"] = time.perf_counter() - t0
        return (lambda r: r / d), info
    apply, amg_info = amg_preconditioner(model, kind, ea, diag_fixed, amg_options)
    info.update(amg_info, setup_time=time.perf_counter() - t0)
    return apply, info
