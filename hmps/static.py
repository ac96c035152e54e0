"""Static answers from dynamics: dynamic relaxation and dynamic load increment.

* **Dynamic relaxation** (``method="dr"``): the full load acts from t = 0 (a step
  load) and the motion is damped by the MPS viscosity ``nu_mps`` (eq. 12).
* **Dynamic load increment** (``method="dli"``): the load rises linearly over
  ``ramp_time`` and is then held; the same viscosity settles what motion is left.

Convergence criterion (checked every ``window`` steps once the load is fully applied):
the monitored read-out moved by at most ``tol_u`` (relative) over the last window, and
the out-of-balance force (internal + load on the free DOFs, viscosity excluded) is at
most ``tol_res`` times the applied load (both as Euclidean norms of force densities).
The first test alone could be fooled by a slow oscillation caught at its turning point;
the residual is large there, so both together are safe.  A run that does not converge
within ``max_steps`` raises :class:`NotConvergedError` with its statistics.
"""
from dataclasses import dataclass, field
import math
import time

import numpy as np
from tqdm.auto import tqdm

from .errors import DivergenceError, InputError, NotConvergedError
from .integrator import Stepper, displacement_gradients
from .kernels import Monitor
from .model import ParticleModel
from .stability import DEFAULT_COURANT, cfl_time_step, critical_time_step

METHODS = ("dr", "dli")

# Default ramp of the dynamic load increment, in body transit times (longest edge / c).
# 20 transits is ~5 periods of the axial bar's first mode: slow enough to excite little.
DEFAULT_RAMP_TRANSITS = 20.0


@dataclass
class StaticResult:
    """Equilibrium found by a dynamic run, with how it was reached."""

    method: str
    u: np.ndarray = field(repr=False)
    readout: float
    steps: int
    sim_time: float
    wall_time: float
    residual: float
    readout_change: float
    dt: float
    nu_mps: float
    ramp_time: float
    history: np.ndarray = field(repr=False)  # read-out after every step
    energies: list = field(default_factory=list, repr=False)  # (t, {...}) per window if asked
    force_evaluations: int | None = None  # None: one a step (the dynamic protocols)
    iterations: int | None = None  # Newton iterations (solve_static "nk"); None: = steps
    info: dict = field(default_factory=dict, repr=False)  # solver-specific figures

    @property
    def stats(self) -> dict:
        """The numbers a report needs to say how this answer converged."""
        out = {k: getattr(self, k) for k in ("method", "readout", "steps", "sim_time", "wall_time", "residual",
                                            "readout_change", "dt", "nu_mps", "ramp_time")}
        out["force_evaluations"] = self.steps if self.force_evaluations is None else self.force_evaluations
        out["iterations"] = self.steps if self.iterations is None else self.iterations
        return out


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
                  record_energies: bool = False, progress: bool = False) -> StaticResult:
    """Static equilibrium of ``model`` by dynamic relaxation or dynamic load increment."""
    if method not in METHODS:
        raise InputError("method", f"unknown method {method!r}; choose one of {METHODS}")
    if not np.any(model.fext):
        raise InputError("loads", "the model carries no load")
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
    bar = tqdm(total=max_steps, disable=not progress, desc=f"{method} n={model.n}", unit="step")
    t_start = time.perf_counter()
    while stepper.steps < max_steps:
        n = min(window, max_steps - stepper.steps)
        h = stepper.advance(n)
        chunks.append(h)
        bar.update(n)
        if record_energies:
            energies.append((stepper.t, stepper.energies()))
        if stepper.steps < ramp_steps + window:
            continue
        scale = max(abs(h).max(), 1e-300)
        change = float((h.max() - h.min()) / scale)
        if change <= tol_u:
            residual = stepper.residual()
            bar.set_postfix(change=f"{change:.1e}", residual=f"{residual:.1e}")
            if residual <= tol_res:
                break
    bar.close()
    history = np.concatenate(chunks) if chunks else np.zeros(0)
    result = StaticResult(method, stepper.u, float(history[-1]), stepper.steps, stepper.t,
                          time.perf_counter() - t_start, residual, change, dt, nu_mps, ramp_time,
                          history, energies)
    if not (change <= tol_u and residual <= tol_res):
        raise NotConvergedError(
            f"{method} did not converge in {stepper.steps} steps (read-out change {change:.2e} > "
            f"{tol_u:g} or residual {residual:.2e} > {tol_res:g}); raise max_steps or adjust nu_mps",
            stats=result.stats)
    return result


# --- one interface for every static solver -------------------------------------------------

def check_inversion(model: ParticleModel, u: np.ndarray, method: str):
    """DivergenceError if the answer ``u`` of ``method`` has a particle with det F <= 0."""
    J = np.linalg.det(displacement_gradients(model, u) + np.eye(3))
    if not J.min() > 0.0:  # also catches NaN
        i = int(np.nanargmin(J)) if np.isfinite(J).any() else 0
        raise DivergenceError(f"{method}: the answer has an inverted particle {i} at X0 = {model.X0[i]} "
                              f"(det F = {J[i]:.3g}): the load is too large for the body",
                              stats={"det_F_min": float(J[i])})


STATIC_METHODS = ("dr", "dli", "kd", "adr", "nk")


def solve_static(model: ParticleModel, monitor: Monitor, method: str = "nk", **options) -> StaticResult:
    """Static equilibrium of ``model`` by any solver, as a :class:`StaticResult`.

    * ``"dr"``, ``"dli"``: the paper's viscous dynamic relaxation / dynamic load increment
      (:func:`solve_dynamic`; options ``nu_mps``, ``dt``, ``ramp_time``, ``tol_u``, ``tol_res``, ...);
    * ``"kd"``: kinetic damping (:func:`hmps.kinetic_damping.kinetic_damping`; options
      ``mass`` ("gershgorin" | "physical"), ``dt``, ``mass_safety``, ``tol_u``, ``tol_res``,
      ``window``, ``max_steps``, ``ea``);
    * ``"adr"``: adaptive dynamic relaxation (:func:`hmps.adaptive_dr.adaptive_dr`, same options);
    * ``"nk"``: Newton-Krylov (:func:`hmps.newton_krylov.newton_krylov`; options
      ``load_steps``, ``tol_res``, ``krylov`` ("cg" | "minres"), ``preconditioner``
      ("auto" | "blockjacobi" | "twolevel" | "fem" | "tangent" | "jacobi" | "none"), ``ea``, ``max_newton``, ``max_krylov``).

    ``steps`` counts time steps (pseudo-steps for kd/adr, Krylov iterations for nk),
    ``force_evaluations`` internal-force evaluations (a tangent product counted as one).
    """
    if method in METHODS:
        r = solve_dynamic(model, monitor, method=method, **options)
        r.info = {"steps_per_force_evaluation": 1}
        return r
    if method not in STATIC_METHODS:
        raise InputError("method", f"unknown method {method!r}; choose one of {STATIC_METHODS}")
    if method == "nk":
        from .newton_krylov import newton_krylov
        out = newton_krylov(model, monitor, **options)
        return StaticResult(method, out["u"], out["readout"], out["info"]["krylov_total"], 0.0,
                            out["wall_time"], out["residual"], math.nan, math.nan, 0.0, 0.0,
                            out["history"], [], out["force_evaluations"], out["iterations"], out["info"])
    from .adaptive_dr import MODE_ADR, MODE_KINETIC, pseudo_dynamic
    try:
        out = pseudo_dynamic(model, monitor, MODE_ADR if method == "adr" else MODE_KINETIC, **options)
    except NotConvergedError as e:
        if e.stats and not math.isfinite(e.stats.get("residual", 0.0)):
            raise DivergenceError(f"{method}: the state became non-finite ({e}); the load is too large for "
                                  "the body (particle inversion) or the pseudo-time step is unstable",
                                  stats=e.stats) from e
        raise
    check_inversion(model, out["u"], method)
    return StaticResult(method, out["u"], out["readout"], out["steps"], 0.0, out["wall_time"],
                        out["residual"], out["readout_change"], out["dt"], 0.0, 0.0, out["history"],
                        [], out["force_evaluations"], out["steps"], out["info"])
