"""Energy sums of a state: the SVK strain energy and the stabilization energy (per unit volume),
with per-particle constants (a scalar is taken as the same value for every particle)."""
import numpy as np
from numba import njit, prange

from .tensor3 import green_lagrange, load9, svk_energy
from .types import OPTS


def per_particle(x, n: int) -> np.ndarray:
    """``x`` as a float64 array of shape (n,) (a scalar is repeated)."""
    a = np.asarray(x, dtype=float)
    if a.ndim == 0:
        return np.full(n, float(a))
    if a.shape != (n,):
        raise ValueError(f"expected a scalar or shape ({n},), got {a.shape}")
    return np.ascontiguousarray(a)


@njit(parallel=True, **OPTS)
def _strain_sum(H, mu, lam):
    total = 0.0
    for i in prange(H.shape[0]):
        total += svk_energy(green_lagrange(load9(H, i)), mu[i], lam[i])
    return total


@njit(parallel=True, **OPTS)
def _stabilization_sum(geo, u, H, stab_coef):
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
        total += 0.5 * stab_coef[i] * acc
    return total


def strain_energy_density_sum(H, mu, lam) -> float:
    """sum_i psi_i(E_i) over particles with their Lamé constants ``mu``, ``lam`` ((n,) or
    scalars); multiply by the particle volume for energy."""
    n = H.shape[0]
    return _strain_sum(H, per_particle(mu, n), per_particle(lam, n))


def stabilization_energy_density_sum(geo, u, H, stab_coef) -> float:
    """sum_i (c_i/2) sum_j w_ij |z_ij|^2 with z_ij = (u_j - u_i) - H_i r0_ij, ``c = stab_coef``
    ((n,) or a scalar)."""
    return _stabilization_sum(geo, u, H, per_particle(stab_coef, u.shape[0]))
