"""The explicit time step: symplectic Euler (eqs. 10-11) around the two force passes.

One step from time t: the fixed DOFs take ``load_scale(t) * u_fixed``, the force of the
state (u, v) is evaluated (:mod:`hmps.kernels.passes`) and projected onto the
mean-displacement constraints (:mod:`hmps.kernels.constraints`), then ``v += dt f / rho``
and ``u += dt v``; the read-out is recorded after the step.
"""
from numba import njit, prange

from .constraints import project
from .passes import force_pass, stress_pass
from .types import OPTS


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
