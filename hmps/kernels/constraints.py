"""Mean-displacement constraints: the mean of a displacement component over a set of
particles held at zero (a pin through the centroid of a slab, free to rotate).

A constraint k is ``sum_d w_d x_d = 0`` over the flat DOFs ``d = c_dof[c_ptr[k]:c_ptr[k+1]]``
with weights ``c_w`` (1/n for a mean over n particles).  Constraints never share a DOF
(the model refuses it), so they are independent and each is projected on its own:

* in the dynamics, the acceleration ``a = f / m`` is projected in the mass metric,
  ``a_d -= (w_d / m_d) lambda_k`` with ``lambda_k = sum_d w_d a_d / sum_d w_d^2 / m_d``, so
  ``sum_d w_d v_d`` and ``sum_d w_d u_d`` stay zero (the reaction is ``-w_d lambda_k``, a
  uniform force over the slab for a plain mean);
* in Newton–Krylov, vectors are projected orthogonally (``m_d = 1``).

:func:`project` works on flat (n, 3) fields (DOF ``d = 3 i + c``), :func:`project_soa` on the
structure-of-arrays fields (3, n) of the step kernel, with a per-particle inverse mass.
"""
from numba import njit

from .types import OPTS


@njit(**OPTS)
def project(x, c_ptr, c_dof, c_w, minv):
    """Project the flat vector ``x`` (3n) onto the constraint set, in the metric of the
    diagonal inverse mass ``minv`` (flat 3n, or length 0 for the identity)."""
    unit = minv.shape[0] == 0
    for k in range(c_ptr.shape[0] - 1):
        num = 0.0
        den = 0.0
        for m in range(c_ptr[k], c_ptr[k + 1]):
            d = c_dof[m]
            mi = 1.0 if unit else minv[d]
            num += c_w[m] * x[d]
            den += c_w[m] * c_w[m] * mi
        if den == 0.0:
            continue
        lam = num / den
        for m in range(c_ptr[k], c_ptr[k + 1]):
            d = c_dof[m]
            mi = 1.0 if unit else minv[d]
            x[d] -= mi * c_w[m] * lam


@njit(**OPTS)
def project_soa(x, c_ptr, c_dof, c_w, minv):
    """:func:`project` for a field ``x`` of shape (3, n) (DOF ``d = 3 i + c`` is ``x[c, i]``),
    in the metric of the per-particle inverse mass ``minv`` (n,)."""
    for k in range(c_ptr.shape[0] - 1):
        num = 0.0
        den = 0.0
        for m in range(c_ptr[k], c_ptr[k + 1]):
            d = c_dof[m]
            i = d // 3
            num += c_w[m] * x[d - 3 * i, i]
            den += c_w[m] * c_w[m] * minv[i]
        if den == 0.0:
            continue
        lam = num / den
        for m in range(c_ptr[k], c_ptr[k + 1]):
            d = c_dof[m]
            i = d // 3
            x[d - 3 * i, i] -= minv[i] * c_w[m] * lam
