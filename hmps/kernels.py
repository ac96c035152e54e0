"""Numba kernels of one HMPS step (eqs. 5, 7, 9, 12 of the paper).

Conventions (written once, used everywhere in ``hmps``):

* ``i`` is a particle, ``j`` a neighbour, ``k`` a CSR slot (``ptr[i] <= k < ptr[i+1]``,
  ``j = nbr[k]``, ``w[k] = w0_ij``); ``r0_ij = X0_j - X0_i``.
* The state is the displacement ``u = r - X0`` and the velocity ``v``.  The kernels work
  with the displacement gradient ``H = F - I``, which keeps full precision for the tiny
  strains (~1e-8) of the bending cases: ``F - I = [sum_j w (u_j - u_i) (x) r0_ij] A^-1``
  is exact because ``sum_j w r0 (x) r0 A^-1 = I``.
* Forces are per unit (reference) volume.  ``Q_i = F_i S_i A_i^-1`` so that eq. (9) reads
  ``f_i = sum_j w_ij (Q_i + Q_j) r0_ij``.
* 3x3 matrices inside loops are row-major 9-tuples (registers, no allocation).
"""
from collections import namedtuple

from numba import njit, prange

Geometry = namedtuple("Geometry", "X0 ptr nbr w Ainv")
"""Reference positions (n,3), CSR row pointers, neighbours, weights, inverse shape matrices (n,3,3)."""

Physics = namedtuple("Physics", "mu lam rho visc stab")
"""Lamé constants, density, viscosity ``nu_MPS 2d/(lambda_L n0)`` [1/s per weight], stabilization ``E_a/(lambda_L n0)``."""

Loads = namedtuple("Loads", "fext mask ramp_time")
"""External force per unit volume (n,3), free-DOF mask (1 free, 0 fixed) (n,3), load ramp time (0: step load)."""

Monitor = namedtuple("Monitor", "idx comp wt")
"""Read-out ``sum_m wt[m] u[idx[m], comp[m]]`` recorded after every step."""

_OPTS = dict(cache=True, fastmath={"contract"})


@njit(inline="always")
def load9(M, i):
    return (M[i, 0, 0], M[i, 0, 1], M[i, 0, 2],
            M[i, 1, 0], M[i, 1, 1], M[i, 1, 2],
            M[i, 2, 0], M[i, 2, 1], M[i, 2, 2])


@njit(inline="always")
def store9(M, i, a):
    M[i, 0, 0], M[i, 0, 1], M[i, 0, 2] = a[0], a[1], a[2]
    M[i, 1, 0], M[i, 1, 1], M[i, 1, 2] = a[3], a[4], a[5]
    M[i, 2, 0], M[i, 2, 1], M[i, 2, 2] = a[6], a[7], a[8]


@njit(inline="always")
def mm(a, b):
    """Product of two row-major 3x3 tuples."""
    return (a[0] * b[0] + a[1] * b[3] + a[2] * b[6],
            a[0] * b[1] + a[1] * b[4] + a[2] * b[7],
            a[0] * b[2] + a[1] * b[5] + a[2] * b[8],
            a[3] * b[0] + a[4] * b[3] + a[5] * b[6],
            a[3] * b[1] + a[4] * b[4] + a[5] * b[7],
            a[3] * b[2] + a[4] * b[5] + a[5] * b[8],
            a[6] * b[0] + a[7] * b[3] + a[8] * b[6],
            a[6] * b[1] + a[7] * b[4] + a[8] * b[7],
            a[6] * b[2] + a[7] * b[5] + a[8] * b[8])


@njit(inline="always")
def green_lagrange(h):
    """E = (H + H^T + H^T H) / 2 as a row-major tuple (symmetric)."""
    e00 = h[0] + 0.5 * (h[0] * h[0] + h[3] * h[3] + h[6] * h[6])
    e11 = h[4] + 0.5 * (h[1] * h[1] + h[4] * h[4] + h[7] * h[7])
    e22 = h[8] + 0.5 * (h[2] * h[2] + h[5] * h[5] + h[8] * h[8])
    e01 = 0.5 * (h[1] + h[3] + h[0] * h[1] + h[3] * h[4] + h[6] * h[7])
    e02 = 0.5 * (h[2] + h[6] + h[0] * h[2] + h[3] * h[5] + h[6] * h[8])
    e12 = 0.5 * (h[5] + h[7] + h[1] * h[2] + h[4] * h[5] + h[7] * h[8])
    return (e00, e01, e02, e01, e11, e12, e02, e12, e22)


@njit(inline="always")
def svk_pk2(e, mu, lam):
    """Second Piola–Kirchhoff stress of St. Venant–Kirchhoff, eq. (7): S = 2 mu E + lam tr(E) I."""
    tr = lam * (e[0] + e[4] + e[8])
    m2 = 2.0 * mu
    return (m2 * e[0] + tr, m2 * e[1], m2 * e[2],
            m2 * e[3], m2 * e[4] + tr, m2 * e[5],
            m2 * e[6], m2 * e[7], m2 * e[8] + tr)


@njit(inline="always")
def svk_energy(e, mu, lam):
    """Strain-energy density psi = mu E:E + lam/2 tr(E)^2."""
    tr = e[0] + e[4] + e[8]
    ee = 0.0
    for a in range(9):
        ee += e[a] * e[a]
    return mu * ee + 0.5 * lam * tr * tr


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


@njit(parallel=True, **_OPTS)
def stress_pass(geo, phys, u, H, Q):
    """Per particle: H = F - I (eq. 5), S (eq. 7), and Q = F S A^-1 for the force pass."""
    for i in prange(u.shape[0]):
        h = displacement_gradient(geo, u, i)
        s = svk_pk2(green_lagrange(h), phys.mu, phys.lam)
        f = (h[0] + 1.0, h[1], h[2], h[3], h[4] + 1.0, h[5], h[6], h[7], h[8] + 1.0)
        store9(H, i, h)
        store9(Q, i, mm(mm(f, s), load9(geo.Ainv, i)))


@njit(parallel=True, **_OPTS)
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
        if phys.stab != 0.0:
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
            f0 += phys.stab * s0
            f1 += phys.stab * s1
            f2 += phys.stab * s2
        if phys.visc != 0.0:
            c0 = c1 = c2 = 0.0
            for k in range(ptr[i], ptr[i + 1]):
                j = nbr[k]
                wk = w[k]
                c0 += wk * (v[j, 0] - v[i, 0])
                c1 += wk * (v[j, 1] - v[i, 1])
                c2 += wk * (v[j, 2] - v[i, 2])
            rv = phys.rho * phys.visc
            f0 += rv * c0
            f1 += rv * c1
            f2 += rv * c2
        out[i, 0] = mask[i, 0] * (f0 + scale * fext[i, 0])
        out[i, 1] = mask[i, 1] * (f1 + scale * fext[i, 1])
        out[i, 2] = mask[i, 2] * (f2 + scale * fext[i, 2])


@njit(parallel=True, **_OPTS)
def symplectic_update(u, v, force, inv_rho, dt):
    """Symplectic Euler, eqs. (10)-(11): v += dt f / rho, then u += dt v."""
    for i in prange(u.shape[0]):
        for c in range(3):
            v[i, c] += dt * inv_rho * force[i, c]
            u[i, c] += dt * v[i, c]


@njit(inline="always")
def load_scale(t, ramp_time):
    """Load factor at time t: a step load (ramp_time 0) or a linear ramp, then held."""
    if ramp_time <= 0.0 or t >= ramp_time:
        return 1.0
    return t / ramp_time


@njit(**_OPTS)
def advance(geo, phys, loads, u, v, H, Q, force, t0, dt, nsteps, monitor, history):
    """Advance ``nsteps`` symplectic Euler steps from time t0; history[s] = read-out after step s."""
    inv_rho = 1.0 / phys.rho
    for s in range(nsteps):
        t = t0 + s * dt
        stress_pass(geo, phys, u, H, Q)
        force_pass(geo, phys, loads, load_scale(t, loads.ramp_time), u, v, H, Q, force)
        symplectic_update(u, v, force, inv_rho, dt)
        acc = 0.0
        for m in range(monitor.idx.shape[0]):
            acc += monitor.wt[m] * u[monitor.idx[m], monitor.comp[m]]
        history[s] = acc


@njit(parallel=True, **_OPTS)
def strain_energy_density_sum(H, mu, lam):
    """sum_i psi(E_i) over particles (multiply by the particle volume for energy)."""
    total = 0.0
    for i in prange(H.shape[0]):
        total += svk_energy(green_lagrange(load9(H, i)), mu, lam)
    return total


@njit(parallel=True, **_OPTS)
def stabilization_energy_density_sum(geo, u, H, stab):
    """sum_i (stab/2) sum_j w_ij |z_ij|^2 with z_ij = (u_j - u_i) - H_i r0_ij."""
    X0, ptr, nbr, w, Ainv = geo
    total = 0.0
    for i in prange(u.shape[0]):
        h = load9(H, i)
        acc = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = nbr[k]
            r0 = X0[j, 0] - X0[i, 0]
            r1 = X0[j, 1] - X0[i, 1]
            r2 = X0[j, 2] - X0[i, 2]
            z0 = u[j, 0] - u[i, 0] - (h[0] * r0 + h[1] * r1 + h[2] * r2)
            z1 = u[j, 1] - u[i, 1] - (h[3] * r0 + h[4] * r1 + h[5] * r2)
            z2 = u[j, 2] - u[i, 2] - (h[6] * r0 + h[7] * r1 + h[8] * r2)
            acc += w[k] * (z0 * z0 + z1 * z1 + z2 * z2)
        total += 0.5 * stab * acc
    return total
