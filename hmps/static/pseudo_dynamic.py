"""Adaptive dynamic relaxation (Underwood 1983, as used for peridynamics by Kilic &
Madenci 2010) and the shared pseudo-dynamic loop of kinetic damping.

Pseudo-dynamics ``M u'' + c M u' = f(u) + f_ext`` with a fictitious diagonal mass chosen
for convergence, not physics:

* mass ``m_i = (1/4) dt^2 sum_j |K_ij| * mass_safety`` from a Gershgorin bound of the
  tangent at u = 0 (:func:`hmps.static.tangent.tangent_abs_row_sums`, exact row sums of the
  assembled-free HMPS tangent), ``dt = 1``: every mode of ``M^-1 K`` then has
  ``omega dt <= 2`` (the central-difference limit), whatever the particle size;
* damping ``c^n = 2 sqrt(u^T K1 u / u^T u)`` each step, one global scalar: the
  Rayleigh quotient of the local diagonal stiffness estimate
  ``K1_ii = -(a_i^n - a_i^(n-1)) / (dt v_i^(n-1/2))`` (a = f/m), i.e. critical damping of
  the currently dominant (lowest) mode;
* update ``v^(n+1/2) = ((2 - c dt) v^(n-1/2) + 2 dt a^n) / (2 + c dt)``,
  ``u^(n+1) = u^n + dt v^(n+1/2)``, ``v^(1/2) = dt a^0 / 2``.

One force evaluation a step.  The kinetic-damping variant (``mode=1``, Cundall; Topping
& Khan) runs the undamped update and zeroes the velocities at each peak of the total
kinetic energy.  A peak is detected one step late (the kinetic energy fell): the
displacement goes back to the peak estimate ``u^n - (dt/2) v^(n-1/2)``, the velocities are
zeroed and the motion restarts with a half step ``v^(1/2) = (dt/2) a`` (restarting with a
full step pumps the modes near the stability limit: measured divergence after ~800
steps).  ``mass="physical"`` keeps the density and 0.9x the estimated critical time step.
Prescribed displacements are applied in full from the first step (the fixed DOFs never
move).
"""
import math
import time

import numpy as np
from numba import njit, prange

from continuum.errors import InputError, NotConvergedError

from ..kernels import passes
from ..kernels.constraints import project
from ..kernels.evaluate import internal_force
from ..kernels.types import OPTS, evaluate
from .result import notify
from .tangent import tangent_abs_row_sums

MODE_ADR, MODE_KINETIC = 0, 1


@njit(parallel=True, **OPTS)
def _accel(force, minv, acc):
    for i in prange(force.shape[0]):
        for c in range(3):
            acc[i, c] = force[i, c] * minv[i, c]


@njit(parallel=True, **OPTS)
def _rayleigh(u, v, acc, acc_prev, dt):
    num = 0.0
    den = 0.0
    for i in prange(u.shape[0]):
        for c in range(3):
            den += u[i, c] * u[i, c]
            dv = dt * v[i, c]
            if dv != 0.0:
                num += -u[i, c] * u[i, c] * (acc[i, c] - acc_prev[i, c]) / dv
    return num, den


@njit(parallel=True, **OPTS)
def _damped_update(u, v, acc, c, dt):
    a = (2.0 - c * dt) / (2.0 + c * dt)
    b = 2.0 * dt / (2.0 + c * dt)
    for i in prange(u.shape[0]):
        for k in range(3):
            v[i, k] = a * v[i, k] + b * acc[i, k]
            u[i, k] += dt * v[i, k]


@njit(parallel=True, **OPTS)
def _free_velocity(v, acc, mass, dt):
    ke = 0.0
    for i in prange(v.shape[0]):
        for k in range(3):
            v[i, k] += dt * acc[i, k]
            ke += mass[i, k] * v[i, k] * v[i, k]
    return 0.5 * ke


@njit(parallel=True, **OPTS)
def _move(u, v, dt):
    for i in prange(u.shape[0]):
        for k in range(3):
            u[i, k] += dt * v[i, k]


@njit(**OPTS)
def relax(geo, phys, loads, u, v, H, Q, force, acc, acc_prev, mass, minv, dt, nsteps, mode,
          state, monitor, history):
    """``nsteps`` pseudo-dynamic steps.  state = [step count, c, KE_prev, resets, |f|^2 of the
    last force evaluation]; history[s] = read-out after step s."""
    for s in range(nsteps):
        passes.stress_pass(geo, phys, u, H, Q)
        passes.force_pass(geo, phys, loads, 1.0, u, v, H, Q, force)
        if loads.c_ptr.shape[0] > 1:  # residual without the reactions, then the constrained acceleration
            project(force.reshape(-1), loads.c_ptr, loads.c_dof, loads.c_w, loads.c_w[:0])
        _accel(force, minv, acc)
        if loads.c_ptr.shape[0] > 1:
            project(acc.reshape(-1), loads.c_ptr, loads.c_dof, loads.c_w, minv.reshape(-1))
        r2 = 0.0
        for i in range(force.shape[0]):
            for k in range(3):
                r2 += force[i, k] * force[i, k]
        state[4] = r2
        if mode == 0:
            if state[0] == 0:
                c = 0.0
                _damped_update(u, v, acc, 0.0, 0.5 * dt)  # v^(1/2) = dt a^0 / 2 (from v = 0)
                # _damped_update moved u by dt/2 v; complete to dt v
                _move(u, v, 0.5 * dt)
            else:
                num, den = _rayleigh(u, v, acc, acc_prev, dt)
                c = 2.0 * math.sqrt(num / den) if (den > 0.0 and num > 0.0) else 0.0
                if c * dt > 1.99:
                    c = 1.99 / dt
                _damped_update(u, v, acc, c, dt)
            state[1] = c
            for i in range(acc.shape[0]):
                for k in range(3):
                    acc_prev[i, k] = acc[i, k]
        else:
            restart = state[0] == 0 or state[2] < 0.0
            ke = _free_velocity(v, acc, mass, 0.5 * dt if restart else dt)
            if not restart and ke < state[2]:
                # a kinetic-energy peak has passed: back to the peak estimate
                # u^n - (dt/2) v^(n-1/2), stop every particle, restart with a half step
                for i in range(u.shape[0]):
                    for k in range(3):
                        u[i, k] -= 0.5 * dt * (v[i, k] - dt * acc[i, k])
                v[:] = 0.0
                state[2] = -1.0
                state[3] += 1.0
            else:
                state[2] = ke
                _move(u, v, dt)
        state[0] += 1.0
        val = 0.0
        for m in range(monitor.idx.shape[0]):
            val += monitor.wt[m] * u[monitor.idx[m], monitor.comp[m]]
        history[s] = val


def gershgorin_mass(model, dt=1.0, mass_safety=1.0, ea=None):
    """Fictitious diagonal mass ``(1/4) dt^2 sum_j |K_ij|`` per DOF (n, 3)."""
    rows = tangent_abs_row_sums(model, ea=ea)
    rows = np.where(rows > 0, rows, rows.max())
    return 0.25 * dt * dt * mass_safety * rows


def pseudo_dynamic(model, monitor, mode, mass="gershgorin", dt=None, mass_safety=1.0,
                   tol_u=1e-6, tol_res=1e-4, window=None, max_steps=2_000_000, ea=None,
                   progress=None):
    """Run the loop of :func:`relax` until the read-out settles and the residual is small
    (``progress(info)`` is called after every window)."""
    model.check_static_problem()
    if monitor.idx.size == 0:
        raise InputError("monitor", "the convergence read-out selects no particles")
    t_start = time.perf_counter()
    ea = model.ea if ea is None else ea
    phys = model.physics(0.0, ea)
    n = model.n
    if mass == "gershgorin":
        dt = 1.0 if dt is None else float(dt)
        M = gershgorin_mass(model, dt, mass_safety, ea)
    elif mass == "physical":
        from ..dynamics.limit import critical_time_step
        dt = 0.9 * critical_time_step(model) if dt is None else float(dt)
        M = np.repeat(phys.rho[:, None], 3, axis=1)  # each particle's density
    else:
        raise InputError("mass", f"choose 'gershgorin' or 'physical', got {mass!r}")
    setup = time.perf_counter() - t_start
    minv = 1.0 / M
    u = model.initial_state()
    v = np.zeros((n, 3))
    H = np.zeros((n, 3, 3))
    Q = np.zeros((n, 3, 3))
    force = np.zeros((n, 3))
    acc = np.zeros((n, 3))
    acc_prev = np.zeros((n, 3))
    loads = model.loads(0.0)
    fref = model.reference_force(ea)
    state = np.zeros(5)
    window = window or 200
    chunks = []
    change = residual = math.inf
    while state[0] < max_steps:
        k = int(min(window, max_steps - state[0]))
        h = np.empty(k)
        relax(model.geometry, phys, loads, u, v, H, Q, force, acc, acc_prev, M, minv, dt, k, mode,
              state, monitor, h)
        chunks.append(h)
        if not np.isfinite(h).all():
            break
        scale = max(abs(h).max(), 1e-300)
        change = float((h.max() - h.min()) / scale)
        notify(progress, method="adr" if mode == MODE_ADR else "kd", steps=int(state[0]), budget=max_steps,
               change=change, residual=math.sqrt(state[4]) / fref)
        if change <= tol_u and math.sqrt(state[4]) / fref <= tol_res:
            residual = float(np.linalg.norm(model.project(model.mask * (internal_force(model, u, ea) + model.fext)))
                             / fref)
            if residual <= tol_res:
                break
    steps = int(state[0])
    history = np.concatenate(chunks)
    out = dict(u=u, readout=evaluate(monitor, u), steps=steps, force_evaluations=steps + 1,
               residual=residual if math.isfinite(residual) else math.sqrt(state[4]) / fref,
               readout_change=change, dt=dt, wall_time=time.perf_counter() - t_start,
               history=history,
               info={"mass": mass, "setup_time": setup, "final_damping": float(state[1]),
                     "resets": int(state[3]), "ea": ea})
    if not (change <= tol_u and residual <= tol_res):
        raise NotConvergedError(
            f"{'adaptive DR' if mode == MODE_ADR else 'kinetic damping'} did not converge in {steps} "
            f"steps (read-out change {change:.2e} > {tol_u:g} or residual {out['residual']:.2e} > "
            f"{tol_res:g})", stats={k: out[k] for k in ("steps", "residual", "readout_change")})
    return out

