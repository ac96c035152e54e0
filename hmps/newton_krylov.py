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
* ``"blockjacobi"`` the inverse 3x3 diagonal blocks of the HMPS tangent at u = 0 (exact,
  assembled-free, :func:`hmps.tangent.tangent_diagonal_blocks`): the fastest for the
  unstabilized method (E_a = 0) at every size measured, because it acts on the true
  operator and so sees its near-zero-energy (checkerboard) modes, which an FEM-based
  preconditioner treats as stiff;
* ``"twolevel"`` block Jacobi plus a Galerkin coarse space of trilinear hats every 4
  particles (:class:`hmps.two_level.TwoLevel`): ~25 % fewer iterations than block
  Jacobi, ``3 C^3`` (375) tangent products of set-up;
* ``"jacobi"``  the diagonal of the assembled-free Gershgorin bound (a weak reference);
* ``"none"``;
* ``"auto"`` (default): ``"blockjacobi"``.  Measured on the 0.16 m cantilever at
  l0 = 4 mm (tol_res 1e-6, CG iterations / wall s, 1 thread): E_a/E = 0: block Jacobi
  1094 / 1.5, FEM-AMG 1987 / 6.3; 0.01: 394 / 0.35 vs 378 / 0.64; 0.1: 278 / 0.27 vs
  164 / 0.33; 1: 246 / 0.26 vs 74 / 0.22.  The stabilization removes the soft modes (the
  FEM-AMG then pays off in iterations), but a pyamg V-cycle costs several tangent
  products, so block Jacobi stays as fast or faster in wall time up to E_a ~ E.

Every linear solve is checked on its true residual; one that misses its tolerance
within ``max_krylov`` iterations raises :class:`NotConvergedError`, as does a Newton
iteration that misses ``tol_res`` within ``max_newton`` steps.  Convergence: the
out-of-balance force over the applied load (Euclidean norms of force densities on the
free DOFs, the measure of :meth:`Stepper.residual`) at most ``tol_res``.
"""
import math
import time

import numpy as np
from numba import njit, prange
from scipy.sparse.linalg import LinearOperator, minres

from .errors import InputError, NotConvergedError
from .integrator import displacement_gradients
from .kernels import Loads, _OPTS
from . import kernels
from .readout import evaluate
from . import tangent as tg
from .lattice_fem import lattice_stiffness, rigid_body_modes

PRECONDITIONERS = ("auto", "blockjacobi", "twolevel", "fem", "tangent", "jacobi", "none")
KRYLOV = ("cg", "minres")


def build_preconditioner(model, kind: str = "fem", ea=None, diag_fixed=None, amg_options=None):
    """``(apply, info)``: ``apply(r)`` approximates ``K^-1 r``; info has the set-up figures."""
    if kind not in PRECONDITIONERS:
        raise InputError("preconditioner", f"unknown {kind!r}; choose one of {PRECONDITIONERS}")
    t0 = time.perf_counter()
    mask = model.mask.ravel()
    if kind == "auto":
        kind = "blockjacobi"
    info = {"preconditioner": kind}
    if kind in ("blockjacobi", "twolevel"):
        from .two_level import TwoLevel, apply_blocks, block_jacobi_inverse
        if diag_fixed is None:
            d = tg.tangent_diagonal_blocks(model, ea=ea)
            diag_fixed = float(np.median(np.einsum("ikk->ik", d)[model.mask > 0]))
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


@njit(parallel=True, **_OPTS)
def _dot(a, b):
    acc = 0.0
    for i in prange(a.shape[0]):
        acc += a[i] * b[i]
    return acc


@njit(parallel=True, **_OPTS)
def _cg_step(x, r, p, Ap, alpha):
    """x += alpha p, r -= alpha Ap; returns |r|^2."""
    acc = 0.0
    for i in prange(x.shape[0]):
        x[i] += alpha * p[i]
        r[i] -= alpha * Ap[i]
        acc += r[i] * r[i]
    return acc


@njit(parallel=True, **_OPTS)
def _direction(p, z, beta):
    for i in prange(p.shape[0]):
        p[i] = z[i] + beta * p[i]


@njit(parallel=True, **_OPTS)
def _sub(b, y, out):
    for i in prange(b.shape[0]):
        out[i] = b[i] - y[i]


def pcg(A, b, M, rtol, maxiter, what="CG"):
    """Preconditioned CG from x = 0 to ``|b - A x| <= rtol |b|`` (checked on the true residual).

    Vector updates and inner products are numba kernels: BLAS-backed numpy inner products
    cost ~8 ms each at 24k DOFs on a loaded 2-core machine (thread oversubscription),
    more than the tangent product itself."""
    b = np.ascontiguousarray(b, dtype=float)
    x = np.zeros_like(b)
    r = b.copy()
    bnorm = math.sqrt(_dot(b, b))
    if bnorm == 0:
        return x, 0
    z = np.ascontiguousarray(M(r))
    p = z.copy()
    rz = _dot(r, z)
    it = 0
    target = rtol * bnorm
    while it < maxiter:
        Ap = np.ascontiguousarray(A(p))
        pAp = _dot(p, Ap)
        if not pAp > 0:
            raise NotConvergedError(f"{what}: the operator is not positive definite (p.Ap = {pAp:.3g}) "
                                    f"after {it} iterations", stats={"iterations": it})
        alpha = rz / pAp
        rr = _cg_step(x, r, p, Ap, alpha)
        it += 1
        if math.sqrt(rr) <= target:
            _sub(b, np.ascontiguousarray(A(x)), r)
            if math.sqrt(_dot(r, r)) <= target:
                return x, it
            # drifted recursive residual: restart from the true one
            z = np.ascontiguousarray(M(r))
            p = z.copy()
            rz = _dot(r, z)
            continue
        z = np.ascontiguousarray(M(r))
        rz_new = _dot(r, z)
        _direction(p, z, rz_new / rz)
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


def _residual_and_energy(model, phys, lam, fext, u, H, Q, out, zero):
    """Residual ``r = mask (f_int(u) + lam f_ext)`` (flat) and the total potential energy
    per unit volume ``pi = sum_i psi_i + stabilization - lam f_ext . u``, whose gradient
    on the free DOFs is ``-r``: the merit function of the line search."""
    U = u.reshape(-1, 3)
    kernels.stress_pass(model.geometry, phys, U, H, Q)
    kernels.force_pass(model.geometry, phys, Loads(model.fext, model.mask, 0.0), lam, U, zero, H, Q, out)
    energy = kernels.strain_energy_density_sum(H, phys.mu, phys.lam)
    if phys.stab != 0.0:
        energy += kernels.stabilization_energy_density_sum(model.geometry, U, H, phys.stab)
    return out.ravel().copy(), energy - lam * float(fext @ u)


def min_det_f(model, u) -> float:
    """Smallest det F over the particles for the flat displacement vector ``u``."""
    return float(np.linalg.det(displacement_gradients(model, u.reshape(model.n, 3)) + np.eye(3)).min())


def newton_krylov(model, monitor, load_steps: int = 1, tol_res: float = 1e-8,
                  krylov: str = "cg", preconditioner: str = "auto", ea=None,
                  max_newton: int = 30, max_krylov: int = 20000, eta_max: float = 0.1,
                  amg_options=None, progress: bool = False):
    """Equilibrium by load-stepped inexact Newton; returns a dict for :class:`StaticResult`.

    Step acceptance: the full Newton step is taken when it lowers the total potential
    energy (Armijo, c1 = 1e-4) or the residual norm; otherwise it is cut back by
    safeguarded quadratic interpolation of the energy along the step.  The residual
    norm alone is no merit function here: the first (linear) step of a bending load
    step raises it ~60x (membrane forces of the rotated beam) although it is an
    excellent step (the next two give 5e-2, 1e-6).
    Forcing terms: the first solve of a load step goes to ``0.2 tol_res`` (all the linear
    range needs), later ones to ``eta_k = max(0.2 tol / res_k, min(eta_max, res_k,
    0.9 (res_k / res_(k-1))^2))`` (residuals relative to the load), which keeps the
    quadratic rate of exact Newton near the solution.
    Load steps after the first start from the linear extrapolation of the two last
    converged states (kept only if it lowers the residual).
    """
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
    phys = model.physics(0.0)._replace(stab=ea * model.material.E / (model.lambda_L * model.n0))
    fext = (model.fext * model.mask).ravel()
    fref = np.linalg.norm(fext)
    M, pinfo = build_preconditioner(model, preconditioner, ea=ea, amg_options=amg_options)
    diag_fixed = pinfo.get("diag_fixed", 1.0)
    setup_products = pinfo.get("setup_products", 0)
    n = model.n
    H = np.empty((n, 3, 3))
    Q = np.empty((n, 3, 3))
    out = np.empty((n, 3))
    zero = np.zeros((n, 3))

    def evaluate_at(x, lam):
        r, e = _residual_and_energy(model, phys, lam, fext, x, H, Q, out, zero)
        return r, e, np.linalg.norm(r) / fref

    u = np.zeros(3 * n)
    u_last = None  # previous converged state (for the load-path predictor)
    force_evals = products = newton_its = 0
    krylov_its, residuals, steps_taken = [], [], []
    history = []
    res = math.inf
    solve = (lambda A, b, rt: pcg(A, b, M, rt, max_krylov)) if krylov == "cg" else \
        (lambda A, b, rt: pminres(A, b, M, rt, max_krylov))
    for step in range(1, load_steps + 1):
        lam = step / load_steps
        last = step == load_steps
        tol = tol_res if last else max(tol_res, 1e-6)
        r, energy, res = evaluate_at(u, lam)
        force_evals += 1
        if u_last is not None:  # linear extrapolation of the load path
            trial = 2 * u - u_last
            rt, et, rest = evaluate_at(trial, lam)
            force_evals += 1
            if rest < res:
                r, energy, res = rt, et, rest
                u_conv, u = u, trial
            else:
                u_conv = u
        else:
            u_conv = u
        step_res = [res]
        res_prev = None
        for it in range(max_newton + 1):
            if progress:
                print(f"  load {lam:.3f} newton {it}: residual {res:.3e}")
            if res <= tol:
                break
            if it == max_newton:
                raise NotConvergedError(
                    f"Newton did not converge at load factor {lam:g} in {max_newton} iterations "
                    f"(residual {res:.2e} > {tol:g})",
                    stats={"newton_iterations": newton_its, "residual": res, "krylov": krylov_its,
                           "residuals": residuals + [step_res]})
            A = tg.TangentOperator(model, u.reshape(n, 3), ea=ea, diag_fixed=diag_fixed)
            full = 0.2 * tol / res
            if res_prev is None:
                rtol = min(full, 0.5)
            else:
                rtol = min(0.5, max(full, min(eta_max, res, 0.9 * (res / res_prev) ** 2)))
            res_prev = res
            try:
                du, k = solve(A, r, rtol)
            except NotConvergedError as e:
                jmin = min_det_f(model, u)
                raise NotConvergedError(
                    f"Newton at load factor {lam:g}, iteration {it}: {e}; smallest det F of the iterate "
                    f"{jmin:.3g} (an indefinite tangent: the load passes a limit point of "
                    "the SVK law, e.g. crushing, or inverts the body)",
                    stats={"newton_iterations": newton_its, "residual": res, "load_factor": lam,
                           "det_F_min": jmin}) from e
            products += A.products
            krylov_its.append(k)
            slope = -float(r @ du)  # d pi / d alpha at alpha = 0 (< 0 for an SPD tangent)
            alpha = 1.0
            while True:
                trial = u + alpha * du
                rt, et, rest = evaluate_at(trial, lam)
                force_evals += 1
                if et <= energy + 1e-4 * alpha * slope or rest < res or alpha < 1e-3:
                    break
                # minimizer of the quadratic through pi(0), pi'(0), pi(alpha), kept in [0.1, 0.5] alpha
                denom = 2.0 * (et - energy - slope * alpha)
                a_new = -slope * alpha * alpha / denom if denom > 0 else 0.5 * alpha
                alpha = min(0.5 * alpha, max(0.1 * alpha, a_new))
            steps_taken.append(alpha)
            u, r, energy, res = trial, rt, et, rest
            step_res.append(res)
            newton_its += 1
        residuals.append(step_res)
        u_last = u_conv
        history.append(evaluate(monitor, u.reshape(n, 3)))
    U = u.reshape(n, 3)
    jmin = min_det_f(model, u)
    if jmin <= 0:
        raise NotConvergedError(f"equilibrium found has an inverted particle (det F = {jmin:.3g})",
                                stats={"residual": res})
    return dict(u=U, readout=evaluate(monitor, U), iterations=newton_its,
                force_evaluations=force_evals + products + setup_products, residual=res,
                wall_time=time.perf_counter() - t_start, history=np.array(history),
                info=dict(pinfo, krylov=krylov, krylov_iterations=krylov_its,
                          krylov_total=int(sum(krylov_its)), tangent_products=products,
                          residual_evaluations=force_evals, load_steps=load_steps, ea=ea,
                          newton_residuals=residuals, step_lengths=steps_taken))
