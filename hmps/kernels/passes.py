"""The two neighbour passes of an HMPS force evaluation on the plain CSR geometry (eqs. 5,
7, 9, 12 of the paper), off the time loop: internal force, energies, residuals, the static
solvers and the tangent products.  (The time step runs the faster passes of
:mod:`hmps.kernels.twopass`; both give the same force to round-off.)

* :func:`stress_pass`: per particle, H = F - I by the weighted least squares of eq. (5),
  S by eq. (7) with the particle's Lamé constants, and Q = F S A^-1;
* :func:`force_pass`: per particle, the force of eq. (9), the zero-energy-mode
  stabilization ``sum_j w [(c_i + c_j)(u_j - u_i) - (c_i H_i + c_j H_j) r0_ij]`` (the force of
  the energy ``(1/2) sum_i c_i sum_j w |z_ij|^2``), the MPS viscosity ``rho_i nu L(v)`` of
  eq. (12) and the external load, on the free DOFs.

Conventions and the per-particle Physics: :mod:`hmps.kernels.types`.
"""
from numba import njit, prange

from .tensor3 import green_lagrange, load9, mm, store9, svk_pk2
from .types import OPTS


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
        s = svk_pk2(green_lagrange(h), phys.mu[i], phys.lam[i])
        f = (h[0] + 1.0, h[1], h[2], h[3], h[4] + 1.0, h[5], h[6], h[7], h[8] + 1.0)
        store9(H, i, h)
        store9(Q, i, mm(mm(f, s), load9(geo.Ainv, i)))


@njit(parallel=True, **OPTS)
def force_pass(geo, phys, loads, scale, u, v, H, Q, out):
    """Force per unit volume on the free DOFs: eq. (9) + stabilization + scale * loads + eq. (12)."""
    X0, ptr, nbr, w, Ainv = geo
    fext, mask = loads.fext, loads.mask
    stab = phys.stab_coef
    use_stab = False
    for i in range(stab.shape[0]):
        if stab[i] != 0.0:
            use_stab = True
            break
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
        if use_stab:
            # c_i z_ij - c_j z_ji = (c_i + c_j)(u_j - u_i) - (c_i H_i + c_j H_j) r0_ij
            ci = stab[i]
            h = load9(H, i)
            s0 = s1 = s2 = 0.0
            for k in range(ptr[i], ptr[i + 1]):
                j = nbr[k]
                wk = w[k]
                cj = stab[j]
                cc = ci + cj
                r0 = X0[j, 0] - x0
                r1 = X0[j, 1] - x1
                r2 = X0[j, 2] - x2
                s0 += wk * (cc * (u[j, 0] - u[i, 0]) - (ci * h[0] + cj * H[j, 0, 0]) * r0
                            - (ci * h[1] + cj * H[j, 0, 1]) * r1 - (ci * h[2] + cj * H[j, 0, 2]) * r2)
                s1 += wk * (cc * (u[j, 1] - u[i, 1]) - (ci * h[3] + cj * H[j, 1, 0]) * r0
                            - (ci * h[4] + cj * H[j, 1, 1]) * r1 - (ci * h[5] + cj * H[j, 1, 2]) * r2)
                s2 += wk * (cc * (u[j, 2] - u[i, 2]) - (ci * h[6] + cj * H[j, 2, 0]) * r0
                            - (ci * h[7] + cj * H[j, 2, 1]) * r1 - (ci * h[8] + cj * H[j, 2, 2]) * r2)
            f0 += s0
            f1 += s1
            f2 += s2
        if phys.viscous_coef != 0.0:
            c0 = c1 = c2 = 0.0
            for k in range(ptr[i], ptr[i + 1]):
                j = nbr[k]
                wk = w[k]
                c0 += wk * (v[j, 0] - v[i, 0])
                c1 += wk * (v[j, 1] - v[i, 1])
                c2 += wk * (v[j, 2] - v[i, 2])
            rv = phys.rho[i] * phys.viscous_coef
            f0 += rv * c0
            f1 += rv * c1
            f2 += rv * c2
        out[i, 0] = mask[i, 0] * (f0 + scale * fext[i, 0])
        out[i, 1] = mask[i, 1] * (f1 + scale * fext[i, 1])
        out[i, 2] = mask[i, 2] * (f2 + scale * fext[i, 2])
