"""Quasi-static Newton-Krylov solver for the discrete HMPS equilibrium.

Solves ``mask * (f_int(u) + lambda f_ext) = 0`` (eq. 9 + stabilization + loads, fixed
DOFs held at zero) for the load factors ``lambda = 1/N, 2/N, ..., 1`` (``load_steps``
N; one suffices in the linear range).  Each Newton step solves ``K du = r`` with the
tangent ``K = -d(mask f)/du`` (the Hessian of the discrete strain energy over V,
symmetric), applied matrix-free (:class:`hmps.tangent.TangentOperator`, exact
linearization, ~one force evaluation a product) by preconditioned CG (default) or
MINRES.  Preconditioners (``preconditioner=``):

* ``"fem"``     smoothed-aggregation AMG (pyamg, rigid-body near-null space) of the Hex1
  stiffness on the particle lattice (:mod:`hmps.lattice_fem`): cheap (27-point
  stencil), built once for all Newton steps;
* ``"tangent"`` the same AMG of the assembled HMPS tangent at u = 0
  (:func:`hmps.tangent.assemble_tangent`): sees the soft spurious modes, but the
  matrix has ~8x the entries, so its set-up and cycles cost more;
* ``"jacobi"``  the diagonal of the assembled-free Gershgorin bound (a weak reference);
* ``"none"``.

Every linear solve is checked on its true residual; one that misses its tolerance
within ``max_krylov`` iterations raises :class:`NotConvergedError`, as does a Newton
iteration that misses ``tol_res`` within ``max_newton`` steps.  Convergence: the
out-of-balance force over the applied load (Euclidean norms of force densities on the
free DOFs, the measure of :meth:`Stepper.residual`) at most ``tol_res``.
"""
import math
import time

import numpy as np
from scipy.sparse.linalg import LinearOperator, minres

from .errors import InputError, NotConvergedError
from .integrator import displacement_gradients, internal_force
from .readout import evaluate
from . import tangent as tg
from .lattice_fem import lattice_stiffness, rigid_body_modes

PRECONDITIONERS = ("fem", "tangent", "jacobi", "none")
KRYLOV = ("cg", "minres")


def build_preconditioner(model, kind: str = "fem", ea=None, diag_fixed=None, amg_options=None):
    """``(apply, info)``: ``apply(r)`` approximates ``K^-1 r``; info has the set-up figures."""
    if kind not in PRECONDITIONERS:
        raise InputError("preconditioner", f"unknown {kind!r}; choose one of {PRECONDITIONERS}")
    t0 = time.perf_counter()
    mask = model.mask.ravel()
    info = {"preconditioner": kind}
    if kind == "none":
        info["setup_time"] = 0.0
        return (lambda r: np.array(r, copy=True)), info
    if kind == "jacobi":
        d = tg.tangent_abs_row_sums(model, ea=ea).ravel()
        d = np.where(mask > 0, d, diag_fixed if diag_fixed else d.mean())
        info["setup_time"] = time.perf_counter() - t0
        return (lambda r: r / d), info
    import pyamg
    K = lattice_stiffness(model) if kind == "fem" else tg.assemble_tangent(model, ea=ea)
    if diag_fixed is None:
        diag_fixed = float(np.median(K.diagonal()))
    K = tg.apply_supports(K, model.mask, diag_fixed)
    opts = dict(B=rigid_body_modes(model), strength=("symmetric", {"theta": 0.0}),
                smooth=("jacobi", {"omega": 4.0 / 3.0, "degree": 1}),
                presmoother=("gauss_seidel", {"sweep": "symmetric", "iterations": 1}),
                postsmoother=("gauss_seidel", {"sweep": "symmetric", "iterations": 1}),
                max_coarse=500)
    opts.update(amg_options or {})
    ml = pyamg.smoothed_aggregation_solver(K, **opts)
    M = ml.aspreconditioner(cycle="V")
    info.update(setup_time=time.perf_counter() - t0, nnz=int(K.nnz), levels=len(ml.levels),
                operator_complexity=float(ml.operator_complexity()), diag_fixed=diag_fixed)
    return M.matvec, info


def pcg(A, b, M, rtol, maxiter, what="CG"):
    """Preconditioned CG from x = 0 to ``|b - A x| <= rtol |b|`` (checked on the true residual)."""
    x = np.zeros_like(b)
    r = b.copy()
    bnorm = np.linalg.norm(b)
    if bnorm == 0:
        return x, 0
    z = M(r)
    p = z.copy()
    rz = r @ z
    it = 0
    target = rtol * bnorm
    while it < maxiter:
        Ap = A(p)
        pAp = p @ Ap
        if not pAp > 0:
            raise NotConvergedError(f"{what}: the operator is not positive definite (p.Ap = {pAp:.3g}) "
                                    f"after {it} iterations", stats={"iterations": it})
        alpha = rz / pAp
        x += alpha * p
        r -= alpha * Ap
        it += 1
        if np.linalg.norm(r) <= target:
            true = np.linalg.norm(b - A(x))
            if true <= target:
                return x, it
            r = b - A(x)  # drifted recursive residual: restart from the true one
            z = M(r)
            p = z.copy()
            rz = r @ z
            continue
        z = M(r)
        rz_new = r @ z
        p = z + (rz_new / rz) * p
        rz = rz_new
    true = np.linalg.norm(b - A(x)) / bnorm
    raise NotConvergedError(f"{what} did not reach relative residual {rtol:.2e} in {maxiter} "
                            f"iterations (true residual {true:.2e})",
                            stats={"iterations": it, "residual": true})


def pminres(A, b, M, rtol, maxiter):
    """Preconditioned MINRES (scipy), checked on the true residual."""
    n = b.size
    counter = [0]

    def cb(_):
        counter[0] += 1

    op = LinearOperator((n, n), matvec=A, dtype=float)
    prec = LinearOperator((n, n), matvec=M, dtype=float)
    x, _ = minres(op, b, M=prec, rtol=rtol, maxiter=maxiter, callback=cb)
    bnorm = np.linalg.norm(b)
    true = np.linalg.norm(b - A(x)) / bnorm if bnorm else 0.0
    if not true <= rtol * 1.0001:
        # MINRES measures the preconditioned residual; polish with a few more sweeps
        x2, _ = minres(op, b, M=prec, x0=x, rtol=rtol * 0.1, maxiter=maxiter, callback=cb)
        true2 = np.linalg.norm(b - A(x2)) / bnorm
        if true2 <= rtol:
            return x2, counter[0]
        raise NotConvergedError(f"MINRES did not reach relative residual {rtol:.2e} in {counter[0]} "
                                f"iterations (true residual {min(true, true2):.2e})",
                                stats={"iterations": counter[0], "residual": min(true, true2)})
    return x, counter[0]


def newton_krylov(model, monitor, load_steps: int = 1, tol_res: float = 1e-8,
                  krylov: str = "cg", preconditioner: str = "fem", ea=None,
                  max_newton: int = 30, max_krylov: int = 3000, eta_max: float = 0.9,
                  amg_options=None, progress: bool = False):
    """Equilibrium by load-stepped inexact Newton; returns a dict for :class:`StaticResult`."""
    if krylov not in KRYLOV:
        raise InputError("krylov", f"unknown {krylov!r}; choose one of {KRYLOV}")
    if not (isinstance(load_steps, int) and load_steps >= 1):
        raise InputError("load_steps", f"need an integer >= 1, got {load_steps!r}")
    if not tol_res > 0:
        raise InputError("tol_res", f"must be > 0, got {tol_res!r}")
    if not np.any(model.fext * model.mask):
        raise InputError("loads", "the model carries no load on its free DOFs")
    t_start = time.perf_counter()
    ea = model.ea if ea is None else ea
    mask = model.mask.ravel()
    fext = (model.fext * model.mask).ravel()
    fref = np.linalg.norm(fext)
    M, pinfo = build_preconditioner(model, preconditioner, ea=ea, amg_options=amg_options)
    diag_fixed = pinfo.get("diag_fixed", 1.0)
    n = model.n
    u = np.zeros(3 * n)
    force_evals = products = newton_its = 0
    krylov_its = []
    history = []
    res = math.inf
    solve = (lambda A, b, rt: pcg(A, b, M, rt, max_krylov)) if krylov == "cg" else \
        (lambda A, b, rt: pminres(A, b, M, rt, max_krylov))
    du_prev = None
    for step in range(1, load_steps + 1):
        lam = step / load_steps
        if du_prev is not None:
            u = u + du_prev  # linear extrapolation of the load path (predictor)
        u_start = u.copy()
        for it in range(max_newton + 1):
            r = mask * (internal_force(model, u.reshape(n, 3), ea).ravel() + lam * fext)
            force_evals += 1
            res = np.linalg.norm(r) / fref
            last = step == load_steps
            tol = tol_res if last else max(tol_res, 1e-6)
            if progress:
                print(f"  load {lam:.3f} newton {it}: residual {res:.3e}")
            if res <= tol:
                break
            if it == max_newton:
                raise NotConvergedError(
                    f"Newton did not converge at load factor {lam:g} in {max_newton} iterations "
                    f"(residual {res:.2e} > {tol:g})",
                    stats={"newton_iterations": newton_its, "residual": res, "krylov": krylov_its})
            A = tg.TangentOperator(model, u.reshape(n, 3), ea=ea, diag_fixed=diag_fixed)
            # forcing term: the first solve of a load step lands just below the tolerance
            # (all that the linear range needs); later ones follow Eisenstat-Walker (choice 2)
            full = 0.2 * tol / res
            if it == 0:
                rtol = min(full, 0.5)
            else:
                rtol = min(0.5, max(full, eta_max * (res / res_prev) ** 2))
            res_prev = res
            du, k = solve(A, r, rtol)
            products += A.products
            krylov_its.append(k)
            # backtracking on the residual norm (rarely active below ~20 degree rotations)
            alpha = 1.0
            while True:
                trial = u + alpha * du
                rt = mask * (internal_force(model, trial.reshape(n, 3), ea).ravel() + lam * fext)
                force_evals += 1
                if np.linalg.norm(rt) / fref < res or alpha < 1 / 16:
                    break
                alpha *= 0.5
            u = trial
            newton_its += 1
        du_prev = u - u_start if step < load_steps else None
        history.append(evaluate(monitor, u.reshape(n, 3)))
    U = u.reshape(n, 3)
    J = np.linalg.det(displacement_gradients(model, U) + np.eye(3))
    if J.min() <= 0:
        raise NotConvergedError(f"equilibrium found has an inverted particle (det F = {J.min():.3g})",
                                stats={"residual": res})
    return dict(u=U, readout=evaluate(monitor, U), iterations=newton_its,
                force_evaluations=force_evals + products, residual=res,
                wall_time=time.perf_counter() - t_start, history=np.array(history),
                info=dict(pinfo, krylov=krylov, krylov_iterations=krylov_its,
                          krylov_total=int(sum(krylov_its)), tangent_products=products,
                          residual_evaluations=force_evals, load_steps=load_steps, ea=ea))
