"""The same HMPS step in plain vectorized NumPy (no Numba).

An independent implementation of eqs. (5), (7), (9), (12) and the zero-energy-mode
stabilization over pair arrays, with per-particle material (the arrays of
:class:`hmps.kernels.types.Physics`), used as the baseline of
``benchmarks/step_throughput.py`` and by the tests to cross-check the Numba kernels.  It
allocates freely and is written for clarity, not speed.
"""
import numpy as np

from hmps.setup.model import ParticleModel


class NumpyStep:
    """Pair arrays of a model and one symplectic Euler step on them (no supports' prescribed
    values, no mean constraints: the fixed DOFs simply get no force)."""

    def __init__(self, model: ParticleModel, nu_mps: float = 0.0, ea: float | None = None):
        g = model.geometry
        self.n = model.n
        self.rows = np.repeat(np.arange(model.n), np.diff(g.ptr))
        self.cols = g.nbr.astype(np.int64)
        self.w = g.w
        self.r0 = model.X0[self.cols] - model.X0[self.rows]
        self.Ainv = g.Ainv
        self.phys = model.physics(nu_mps, ea)
        self.fext, self.mask = model.fext, model.mask

    def _sum_rows(self, values):
        """sum over the CSR row (particle i) of per-pair values of shape (m, ...)."""
        flat = values.reshape(len(values), -1)
        out = np.stack([np.bincount(self.rows, flat[:, c], self.n) for c in range(flat.shape[1])], 1)
        return out.reshape((self.n,) + values.shape[1:])

    def force(self, u, v):
        """Force per unit volume on the free DOFs (elastic + stabilization + viscous + loads)."""
        p = self.phys
        du = u[self.cols] - u[self.rows]
        B = self._sum_rows(self.w[:, None, None] * du[:, :, None] * self.r0[:, None, :])
        H = B @ self.Ainv
        E = 0.5 * (H + H.transpose(0, 2, 1) + H.transpose(0, 2, 1) @ H)
        S = 2 * p.mu[:, None, None] * E + p.lam[:, None, None] * np.trace(E, axis1=1, axis2=2)[:, None, None] * np.eye(3)
        Q = (H + np.eye(3)) @ S @ self.Ainv
        qsum = Q[self.rows] + Q[self.cols]
        f = self._sum_rows(self.w[:, None] * np.einsum("mab,mb->ma", qsum, self.r0))
        c = p.stab_coef
        if np.any(c):
            # force of (1/2) sum_i c_i sum_j w |z_ij|^2: sum_j w (c_i z_ij - c_j z_ji)
            z_ij = du - np.einsum("mab,mb->ma", H[self.rows], self.r0)
            z_ji = -du + np.einsum("mab,mb->ma", H[self.cols], self.r0)
            f += self._sum_rows(self.w[:, None] * (c[self.rows, None] * z_ij - c[self.cols, None] * z_ji))
        if p.viscous_coef:
            f += p.rho[:, None] * p.viscous_coef * self._sum_rows(self.w[:, None] * (v[self.cols] - v[self.rows]))
        return self.mask * (f + self.fext)

    def step(self, u, v, dt):
        """One symplectic Euler step in place."""
        v += dt * self.force(u, v) / self.phys.rho[:, None]
        u += dt * v
