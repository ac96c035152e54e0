"""The paper's static protocols, built on the explicit dynamics: dynamic relaxation and
dynamic load increment.

* **Dynamic relaxation** (``method="dr"``): the full load acts from t = 0 (a step
  load) and the motion is damped by the MPS viscosity ``nu_mps`` (eq. 12).
* **Dynamic load increment** (``method="dli"``): the load rises linearly over
  ``ramp_time`` and is then held; the same viscosity settles what motion is left.

Convergence criterion (checked every ``window`` steps once the load is fully applied):
the monitored read-out moved by at most ``tol_u`` (relative) over the last window, and
the out-of-balance force (internal + load on the free DOFs, viscosity excluded) is at
most ``tol_res`` times the reference force of the model (the applied load, plus the
out-of-balance force of the prescribed displacements; Euclidean norms of force densities,
:meth:`~hmps.setup.model.ParticleModel.reference_force`).
The first test alone could be fooled by a slow oscillation caught at its turning point;
the residual is large there, so both together are safe.  A run that does not converge
within ``max_steps`` raises :class:`NotConvergedError` with its statistics.
"""
import math
import time

import numpy as np

from continuum.errors import InputError, NotConvergedError

from ..dynamics.integrator import Stepper
from ..dynamics.limit import DEFAULT_COURANT, cfl_time_step, critical_time_step
from ..kernels.types import Monitor
from ..setup.model import ParticleModel
from .result import StaticResult, notify

METHODS = ("dr", "dli")

# Default ramp of the dynamic load increment, in body transit times (longest edge / c).
# 20 transits is ~5 periods of the axial bar's first mode: slow enough to excite little.
DEFAULT_RAMP_TRANSITS = 20.0


def transit_time(model: ParticleModel) -> float:
    """Time a P-wave needs to cross the longest edge of the body."""
    return max(model.shape) * model.l0 / model.material.p_wave_speed


# A default step is kept this far below the estimated limit when viscosity, not the
# Courant number, sets it (the estimate was accurate to < 5 % in every check made).
LIMIT_SAFETY = 0.9


def choose_time_step(model: ParticleModel, nu_mps: float, dt: float | None, courant: float,
                     with_limit: bool = False):
    """The requested ``dt``, refused if above the estimated stability limit; by default
    ``courant l0/c``, lowered to ``LIMIT_SAFETY`` x the limit where viscosity demands it."""
    limit = critical_time_step(model, nu_mps)
    if dt is None:
        dt = min(cfl_time_step(model, courant), LIMIT_SAFETY * limit)
    if not dt < limit:
        raise InputError("dt", f"time step {dt:.4g} s is above the estimated stability limit "
                               f"{limit:.4g} s (re = {model.re_factor:g} l0, nu_mps = {nu_mps:g} m^2/s)")
    return (dt, limit) if with_limit else dt


def solve_dynamic(model: ParticleModel, monitor: Monitor, method: str = "dr", nu_mps: float = 10.0,
                  dt: float | None = None, courant: float = DEFAULT_COURANT,
                  ramp_time: float | None = None, tol_u: float = 1e-6, tol_res: float = 1e-4,
                  window: int | None = None, max_steps: int = 2_000_000,
                  record_energies: bool = False, progress=None) -> StaticResult:
    """Static equilibrium of ``model`` by dynamic relaxation or dynamic load increment.

    ``progress(info)``, if given, is called after every window with the steps taken, the
    step budget and the last read-out change and residual."""
    if method not in METHODS:
        raise InputError("method", f"unknown method {method!r}; choose one of {METHODS}")
    model.check_static_problem()
    if monitor.idx.size == 0:
        raise InputError("monitor", "the convergence read-out selects no particles")
    dt, limit = choose_time_step(model, nu_mps, dt, courant, with_limit=True)
    if method == "dr":
        ramp_time = 0.0
    elif ramp_time is None:
        ramp_time = DEFAULT_RAMP_TRANSITS * transit_time(model)
    window = window or max(100, int(math.ceil(2 * transit_time(model) / dt)))
    stepper = Stepper(model, dt, nu_mps=nu_mps, ramp_time=ramp_time, monitor=monitor, dt_limit=limit)
    ramp_steps = int(math.ceil(ramp_time / dt))
    chunks, energies = [], []
    change = residual = math.inf
    t_start = time.perf_counter()
    while stepper.steps < max_steps:
        n = min(window, max_steps - stepper.steps)
        h = stepper.advance(n)
        chunks.append(h)
        if record_energies:
            energies.append((stepper.t, stepper.energies()))
        if stepper.steps < ramp_steps + window:
            notify(progress, method=method, steps=stepper.steps, budget=max_steps, stage="ramp")
            continue
        scale = max(abs(h).max(), 1e-300)
        change = float((h.max() - h.min()) / scale)
        if change <= tol_u:
            residual = stepper.residual()
        notify(progress, method=method, steps=stepper.steps, budget=max_steps, change=change, residual=residual)
        if change <= tol_u and residual <= tol_res:
            break
    history = np.concatenate(chunks) if chunks else np.zeros(0)
    result = StaticResult(method=method, u=stepper.u, readout=float(history[-1]), steps=stepper.steps,
                          sim_time=stepper.t, wall_time=time.perf_counter() - t_start, residual=residual,
                          readout_change=change, dt=dt, nu_mps=nu_mps, ramp_time=ramp_time, history=history,
                          energies=energies)
    if not (change <= tol_u and residual <= tol_res):
        raise NotConvergedError(
            f"{method} did not converge in {stepper.steps} steps (read-out change {change:.2e} > "
            f"{tol_u:g} or residual {residual:.2e} > {tol_res:g}); raise max_steps or adjust nu_mps",
            stats=result.stats)
    return result
