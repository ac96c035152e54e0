"""Today's step kernel before the two-pass design (commit ede424a), kept verbatim as the
baseline of ``benchmarks/step_throughput.py`` and of the equality tests
(``tests/test_kernels_twopass.py``): ``stress_pass`` + ``force_pass`` + ``symplectic_update``
in the step loop ``advance``, with the scalar (homogeneous) Physics of that commit.

:func:`scalar_physics` builds that Physics for a homogeneous :class:`hmps.setup.model.ParticleModel`.
Only the imports changed (the 3x3 algebra and the constraint projection are shared with
:mod:`hmps.kernels`, unchanged).
"""
from collections import namedtuple

from numba import njit, prange

from hmps.kernels.constraints import project
from hmps.kernels.tensor3 import green_lagrange, load9, mm, store9, svk_pk2
from hmps.kernels.types import OPTS

Physics = namedtuple("Physics", "mu lam rho viscous_coef stab_coef")
"""Lamé constants, density, viscosity factor ``nu_MPS 2d/(lambda_L n0)``, stabilization factor
``E_a E/(lambda_L n0)``: scalars (one material per body)."""


def scalar_physics(model, nu_mps: float = 0.0, ea: float | None = None) -> Physics:
    """The scalar Physics of a homogeneous model (ValueError for several materials)."""
    if len(model.materials) != 1:
        raise ValueError("the baseline kernel takes one material per body")
    m = model.material
    ea = model.ea if ea is None else float(ea)
    return Physics(m.mu, m.lam, m.rho, model.viscosity_coefficient(nu_mps),
                   ea * m.E / (model.lambda_L * model.n0))


# --- hmps/kernels/passes.py at ede424a -------------------------------------------------------
@njit(inline="always")
def displacement_gradient(geo, u, i):
    """H_i = F_i - I by the weighted least squares of eq. (5)."""
    X0, ptr, nbr, w, Ainv = geo
    x0, x1, x2 = X0[i, 0], X0[i, 1], X0[i, 2]
    u0, u1, u2 = u[i, 0], u[i, 1], u[i, 2]
    b0 = b1 = b2 = b3 = b4 = b5 = b6 = b7 = b8 = 0.0
    for k in range(ptr[i], ptr[i + 1]):
        j = nbr[k]
        wk = w[k]
        r0 = X0[j, 0] - x0
        r1 = X0[j, 1] - x1
        r2 = X0[j, 2] - x2
        d0 = wk * (u[j, 0] - u0)
        d1 = wk * (u[j, 1] - u1)
        d2 = wk * (u[j, 2] - u2)
        b0 += d0 * r0
        b1 += d0 * r1
        b2 += d0 * r2
        b3 += d1 * r0
        b4 += d1 * r1
        b5 += d1 * r2
        b6 += d2 * r0
        b7 += d2 * r1
        b8 += d2 * r2
    return mm((b0, b1, b2, b3, b4, b5, b6, b7, b8), load9(Ainv, i))


@njit(parallel=True, **OPTS)
def stress_pass(geo, phys, u, H, Q):
    """Per particle: H = F - I (eq. 5), S (eq. 7), and Q = F S A^-1 for the force pass."""
    for i in prange(u.shape[0]):
        h = displacement_gradient(geo, u, i)
        s = svk_pk2(green_lagrange(h), phys.mu, phys.lam)
        f = (h[0] + 1.0, h[1], h[2], h[3], h[4] + 1.0, h[5], h[6], h[7], h[8] + 1.0)
        store9(H, i, h)
        store9(Q, i, mm(mm(f, s), load9(geo.Ainv, i)))


@njit(parallel=True, **OPTS)
def force_pass(geo, phys, loads, scale, u, v, H, Q, out):
    """Force per unit volume on the free DOFs: eq. (9) + stabilization + scale * loads + eq. (12)."""
    X0, ptr, nbr, w, Ainv = geo
    fext, mask = loads.fext, loads.mask
    for i in prange(u.shape[0]):
        x0, x1, x2 = X0[i, 0], X0[i, 1], X0[i, 2]
        q = load9(Q, i)
        f0 = f1 = f2 = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = nbr[k]
            wk = w[k]
            r0 = X0[j, 0] - x0
            r1 = X0[j, 1] - x1
            r2 = X0[j, 2] - x2
            f0 += wk * ((q[0] + Q[j, 0, 0]) * r0 + (q[1] + Q[j, 0, 1]) * r1 + (q[2] + Q[j, 0, 2]) * r2)
            f1 += wk * ((q[3] + Q[j, 1, 0]) * r0 + (q[4] + Q[j, 1, 1]) * r1 + (q[5] + Q[j, 1, 2]) * r2)
            f2 += wk * ((q[6] + Q[j, 2, 0]) * r0 + (q[7] + Q[j, 2, 1]) * r1 + (q[8] + Q[j, 2, 2]) * r2)
        if phys.stab_coef != 0.0:
            # z_ij - z_ji = 2 (u_j - u_i) - (H_i + H_j) r0_ij; force c sum_j w (z_ij - z_ji).
            h = load9(H, i)
            s0 = s1 = s2 = 0.0
            for k in range(ptr[i], ptr[i + 1]):
                j = nbr[k]
                wk = w[k]
                r0 = X0[j, 0] - x0
                r1 = X0[j, 1] - x1
                r2 = X0[j, 2] - x2
                s0 += wk * (2.0 * (u[j, 0] - u[i, 0]) - (h[0] + H[j, 0, 0]) * r0
                            - (h[1] + H[j, 0, 1]) * r1 - (h[2] + H[j, 0, 2]) * r2)
                s1 += wk * (2.0 * (u[j, 1] - u[i, 1]) - (h[3] + H[j, 1, 0]) * r0
                            - (h[4] + H[j, 1, 1]) * r1 - (h[5] + H[j, 1, 2]) * r2)
                s2 += wk * (2.0 * (u[j, 2] - u[i, 2]) - (h[6] + H[j, 2, 0]) * r0
                            - (h[7] + H[j, 2, 1]) * r1 - (h[8] + H[j, 2, 2]) * r2)
            f0 += phys.stab_coef * s0
            f1 += phys.stab_coef * s1
            f2 += phys.stab_coef * s2
        if phys.viscous_coef != 0.0:
            c0 = c1 = c2 = 0.0
            for k in range(ptr[i], ptr[i + 1]):
                j = nbr[k]
                wk = w[k]
                c0 += wk * (v[j, 0] - v[i, 0])
                c1 += wk * (v[j, 1] - v[i, 1])
                c2 += wk * (v[j, 2] - v[i, 2])
            rv = phys.rho * phys.viscous_coef
            f0 += rv * c0
            f1 += rv * c1
            f2 += rv * c2
        out[i, 0] = mask[i, 0] * (f0 + scale * fext[i, 0])
        out[i, 1] = mask[i, 1] * (f1 + scale * fext[i, 1])
        out[i, 2] = mask[i, 2] * (f2 + scale * fext[i, 2])


# --- hmps/kernels/step.py at ede424a ---------------------------------------------------------
@njit(inline="always")
def load_scale(t, ramp_time):
    """Load factor at time t: a step load (ramp_time 0) or a linear ramp, then held."""
    if ramp_time <= 0.0 or t >= ramp_time:
        return 1.0
    return t / ramp_time


@njit(parallel=True, **OPTS)
def prescribe(u, loads, scale):
    """Fixed DOFs to ``scale * u_fixed`` (free DOFs untouched)."""
    mask, u_fixed = loads.mask, loads.u_fixed
    for i in prange(u.shape[0]):
        for c in range(3):
            if mask[i, c] == 0.0:
                u[i, c] = scale * u_fixed[i, c]


@njit(parallel=True, **OPTS)
def symplectic_update(u, v, force, inv_rho, dt):
    """Symplectic Euler, eqs. (10)-(11): v += dt f / rho, then u += dt v."""
    for i in prange(u.shape[0]):
        for c in range(3):
            v[i, c] += dt * inv_rho * force[i, c]
            u[i, c] += dt * v[i, c]


@njit(**OPTS)
def advance(geo, phys, loads, u, v, H, Q, force, t0, dt, nsteps, monitor, history):
    """Advance ``nsteps`` symplectic Euler steps from time t0; history[s] = read-out after step s."""
    inv_rho = 1.0 / phys.rho
    for s in range(nsteps):
        t = t0 + s * dt
        scale = load_scale(t, loads.ramp_time)
        if loads.prescribed:
            prescribe(u, loads, scale)
        stress_pass(geo, phys, u, H, Q)
        force_pass(geo, phys, loads, scale, u, v, H, Q, force)
        if loads.c_ptr.shape[0] > 1:  # uniform density: the mass metric is the Euclidean one
            project(force.reshape(-1), loads.c_ptr, loads.c_dof, loads.c_w, loads.c_w[:0])
        symplectic_update(u, v, force, inv_rho, dt)
        acc = 0.0
        for m in range(monitor.idx.shape[0]):
            acc += monitor.wt[m] * u[monitor.idx[m], monitor.comp[m]]
        history[s] = acc
