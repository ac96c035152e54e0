"""The plain data the kernels take: geometry, physics, loads and read-outs (namedtuples of
arrays and scalars, so Numba sees them as tuples), and the Numba options of every kernel.

Conventions (written once, used everywhere in ``hmps``):

* ``i`` is a particle, ``j`` a neighbour, ``k`` a CSR slot (``ptr[i] <= k < ptr[i+1]``,
  ``j = nbr[k]``, ``w[k] = w0_ij``); ``r0_ij = X0_j - X0_i``.
* The state is the displacement ``u = r - X0`` and the velocity ``v``.  The kernels work
  with the displacement gradient ``H = F - I``, which keeps full precision for the tiny
  strains (~1e-8) of the bending cases: ``F - I = [sum_j w (u_j - u_i) (x) r0_ij] A^-1``
  is exact because ``sum_j w r0 (x) r0 A^-1 = I``.
* Material constants are per particle (:data:`Physics`); a body of several materials is a
  particle set whose constants change from particle to particle.
* Forces are per unit (reference) volume.  ``Q_i = F_i S_i A_i^-1`` so that eq. (9) reads
  ``f_i = sum_j w_ij (Q_i + Q_j) r0_ij``.
* 3x3 matrices inside loops are row-major 9-tuples (registers, no allocation).
* Fixed degrees of freedom (``mask == 0``) take the prescribed displacement
  ``load_scale(t) * u_fixed`` (zero unless a support prescribes a value); the force on
  them is zeroed, so they never move under the update.
"""
from collections import namedtuple

import numpy as np

Geometry = namedtuple("Geometry", "X0 ptr nbr w Ainv")
"""Reference positions (n,3), CSR row pointers, neighbours, weights, inverse shape matrices (n,3,3)."""

Physics = namedtuple("Physics", "mu lam rho viscous_coef stab_coef")
"""Per-particle material: Lamé constants ``mu``, ``lam``, density ``rho`` and stabilization
factor ``stab_coef`` ``c_i = E_a E_i/(lambda_L n0)``, float64 arrays of shape (n,); the viscosity
factor ``viscous_coef`` ``nu_MPS 2d/(lambda_L n0)`` [1/s per unit weight] is one scalar (the
viscous force on i is ``rho_i viscous_coef sum_j w (v_j - v_i)``).  The stabilization energy is
``(1/2) sum_i c_i sum_j w_ij |z_ij|^2``.  The step kernel assumes ``stab_coef`` constant over
each material label of its layout (:mod:`hmps.kernels.layout`); built by
:meth:`hmps.setup.model.ParticleModel.physics`."""

Loads = namedtuple("Loads", "fext mask ramp_time u_fixed prescribed c_ptr c_dof c_w")
"""External force per unit volume (n,3), free-DOF mask (1 free, 0 fixed) (n,3), load ramp time
(0: step load), prescribed displacement of the fixed DOFs at full load (n,3), whether any is
non-zero (the kernels skip the prescription pass otherwise), and the mean-displacement
constraints in CSR form (see :mod:`hmps.kernels.constraints`; ``c_ptr`` of length 1: none)."""

NO_CONSTRAINTS = (np.zeros(1, np.int64), np.zeros(0, np.int64), np.zeros(0))
"""``(c_ptr, c_dof, c_w)`` of a model without mean-displacement constraints."""

Monitor = namedtuple("Monitor", "idx comp wt")
"""Read-out ``sum_m wt[m] u[idx[m], comp[m]]`` recorded after every step."""

OPTS = dict(cache=True, fastmath={"contract"})
"""Numba options of every kernel: on-disk cache, fused multiply-add allowed, IEEE otherwise."""


def evaluate(monitor: Monitor, u: np.ndarray) -> float:
    """Value of a read-out for a displacement field ``u`` (n, 3)."""
    return float(np.dot(monitor.wt, u[monitor.idx, monitor.comp]))
