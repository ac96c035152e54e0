"""Energy sums of a state: the SVK strain energy and the stabilization energy (per unit volume)."""
from numba import njit, prange

from .tensor3 import green_lagrange, load9, svk_energy
from .types import OPTS


@njit(parallel=True, **OPTS)
def strain_energy_density_sum(H, mu, lam):
    """sum_i psi(E_i) over particles (multiply by the particle volume for energy)."""
    total = 0.0
    for i in prange(H.shape[0]):
        total += svk_energy(green_lagrange(load9(H, i)), mu, lam)
    return total


@njit(parallel=True, **OPTS)
def stabilization_energy_density_sum(geo, u, H, stab_coef):
    """sum_i (c/2) sum_j w_ij |z_ij|^2 with z_ij = (u_j - u_i) - H_i r0_ij, c = ``stab_coef``."""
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
        total += 0.5 * stab_coef * acc
    return total
