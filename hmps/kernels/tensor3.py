"""Register-level 3x3 algebra and the St. Venant–Kirchhoff law for the Numba kernels.

Matrices are row-major 9-tuples; every function is inlined into its caller.  The array
version of the same law (for stress recovery off the time loop) is
:mod:`continuum.material`.
"""
from numba import njit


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
