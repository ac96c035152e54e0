"""Time step of the explicit integrator: the CFL-type default and an estimate of the
discrete stability limit (the measured limit is :mod:`hmps.dynamics.probe`).

* Default ``dt = C l0 / c`` with the P-wave speed ``c = sqrt((lam + 2 mu)/rho)`` (the
  fastest over the model's materials).
  ``DEFAULT_COURANT = 0.5`` is well below the limit estimated by ``critical_time_step``
  for a 10^3 block with eq. (4) weights and nu = 0.3: ``dt_crit c / l0`` = 1.11, 1.18,
  1.49, 1.71, 2.05, 2.33 at re/l0 = 2.0, 2.1, 2.5, 3.0, 3.5, 4.0 (the least-squares
  gradient does not see the lattice's shortest waves, so the limit exceeds l0/c).
  Runs at 0.95x the estimate stayed bounded and at 1.05x diverged within 500 steps
  (re = 2.1 and 3.0, E_a/E = 0, 0.1, 1; ``tests/test_stability.py`` keeps this true).
* The limit itself: symplectic Euler on ``x'' = -w^2 x - g x'`` is stable while
  ``dt^2 w^2 / 4 + dt g / 2 < 1``.  ``w_max^2`` is the largest eigenvalue of the
  linearized, mass-scaled internal force ``-(1/rho_i) df/du`` on the free DOFs (each DOF
  divided by its particle's density; Lanczos, scipy's ``eigsh``,
  on matrix-free central differences of the force kernel), ``g`` a Gershgorin bound of
  the MPS viscosity operator (eq. 12).
"""
import math

import numpy as np
from scipy.sparse.linalg import LinearOperator, eigsh

from ..kernels.evaluate import internal_force
from ..setup.model import ParticleModel

DEFAULT_COURANT = 0.5


def cfl_time_step(model: ParticleModel, courant: float = DEFAULT_COURANT) -> float:
    """``courant * l0 / c`` with the fastest P-wave speed c of the model's materials."""
    return courant * model.l0 / model.p_wave_speed


def max_elastic_frequency_sq(model: ParticleModel, u=None, tol: float = 1e-4) -> float:
    """Largest eigenvalue of ``-(1/rho) df/du`` on the free DOFs (rad^2/s^2), linearized at ``u``
    (``rho`` the density of each DOF's particle), as the symmetric operator
    ``-rho^-1/2 df/du rho^-1/2`` (the same eigenvalues) that Lanczos needs."""
    n = model.n
    u0 = np.zeros((n, 3)) if u is None else np.asarray(u, dtype=float)
    mask = model.mask.ravel()
    s = 1.0 / np.sqrt(np.repeat(model.density, 3))
    # perturbation size: a strain of ~1e-7, far inside the linear range and far above round-off
    eps = 1e-7 * model.l0

    def matvec(x):
        d = (mask * s * np.ravel(x)).reshape(n, 3)
        scale = eps / max(np.abs(d).max(), 1e-300)
        fp = internal_force(model, u0 + scale * d)
        fm = internal_force(model, u0 - scale * d)
        return -mask * s * ((fp - fm).ravel() / (2 * scale))

    op = LinearOperator((3 * n, 3 * n), matvec=matvec, dtype=float)
    rng = np.random.default_rng(0)
    val = eigsh(op, k=1, which="LA", tol=tol, v0=rng.standard_normal(3 * n),
                return_eigenvectors=False)
    return float(val[0])


def viscous_rate_bound(model: ParticleModel, nu_mps: float) -> float:
    """Gershgorin bound of the viscous damping rate g (1/s): 2 * coefficient * max_i sum_j w_ij."""
    if nu_mps == 0:
        return 0.0
    ptr, w = model.geometry.ptr, model.geometry.w
    row_sum = np.add.reduceat(w, ptr[:-1]) if len(w) else np.zeros(1)
    return 2.0 * model.viscosity_coefficient(nu_mps) * float(row_sum.max())


def critical_time_step(model: ParticleModel, nu_mps: float = 0.0, u=None) -> float:
    """Largest stable symplectic-Euler step (estimate): root of dt^2 w^2/4 + dt g/2 = 1."""
    w2 = max_elastic_frequency_sq(model, u)
    g = viscous_rate_bound(model, nu_mps)
    if w2 <= 0:
        return 2.0 / g if g > 0 else math.inf
    return (-g / 2 + math.sqrt(g * g / 4 + w2)) / (w2 / 2)
