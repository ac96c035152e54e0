"""One interface for every static solver: :func:`solve_static`.

Each solver refuses an ill-posed problem before it starts
(:meth:`~hmps.setup.model.ParticleModel.check_static_problem`) and an answer with an
inverted particle after it ends; each returns a :class:`~.result.StaticResult` with the
same statistics.
"""
import math

import numpy as np

from continuum.errors import DivergenceError, InputError, NotConvergedError

from ..kernels.evaluate import displacement_gradients
from ..kernels.types import Monitor
from ..setup.model import ParticleModel
from .newton_krylov import newton_krylov
from .pseudo_dynamic import MODE_ADR, MODE_KINETIC, pseudo_dynamic
from .relaxation import METHODS, solve_dynamic
from .result import StaticResult

STATIC_METHODS = ("dr", "dli", "kd", "adr", "nk")


def check_inversion(model: ParticleModel, u: np.ndarray, method: str):
    """DivergenceError if the answer ``u`` of ``method`` has a particle with det F <= 0."""
    J = np.linalg.det(displacement_gradients(model, u) + np.eye(3))
    if not J.min() > 0.0:  # also catches NaN
        i = int(np.nanargmin(J)) if np.isfinite(J).any() else 0
        raise DivergenceError(f"{method}: the answer has an inverted particle {i} at X0 = {model.X0[i]} "
                              f"(det F = {J[i]:.3g}): the load is too large for the body",
                              stats={"det_F_min": float(J[i])})


def solve_static(model: ParticleModel, monitor: Monitor, method: str = "nk", **options) -> StaticResult:
    """Static equilibrium of ``model`` by any solver, as a :class:`StaticResult`.

    * ``"dr"``, ``"dli"``: the paper's viscous dynamic relaxation / dynamic load increment
      (:func:`hmps.static.relaxation.solve_dynamic`; options ``nu_mps``, ``dt``, ``ramp_time``,
      ``tol_u``, ``tol_res``, ...);
    * ``"kd"``: kinetic damping and ``"adr"``: adaptive dynamic relaxation
      (:func:`hmps.static.pseudo_dynamic.pseudo_dynamic`; options ``mass`` ("gershgorin" |
      "physical"), ``dt``, ``mass_safety``, ``tol_u``, ``tol_res``, ``window``, ``max_steps``, ``ea``);
    * ``"nk"``: Newton-Krylov (:func:`hmps.static.newton_krylov.newton_krylov`; options
      ``load_steps``, ``tol_res``, ``krylov`` ("cg" | "minres"), ``preconditioner``
      (see :data:`hmps.static.preconditioners.PRECONDITIONERS`), ``ea``, ``max_newton``, ``max_krylov``).

    Every solver takes ``progress``, a callback ``progress(info)`` called as it goes.
    ``steps`` counts time steps (pseudo-steps for kd/adr, Krylov iterations for nk),
    ``force_evaluations`` internal-force evaluations (a tangent product counted as one).
    """
    if method not in STATIC_METHODS:
        raise InputError("method", f"unknown method {method!r}; choose one of {STATIC_METHODS}")
    if method in METHODS:
        r = solve_dynamic(model, monitor, method=method, **options)
        r.info = {"steps_per_force_evaluation": 1}
        return r
    if method == "nk":
        out = newton_krylov(model, monitor, **options)
        return StaticResult(method=method, u=out["u"], readout=out["readout"], steps=out["info"]["krylov_total"],
                            sim_time=0.0, wall_time=out["wall_time"], residual=out["residual"],
                            readout_change=math.nan, dt=math.nan, nu_mps=0.0, ramp_time=0.0,
                            history=out["history"], force_evaluations=out["force_evaluations"],
                            iterations=out["iterations"], info=out["info"])
    try:
        out = pseudo_dynamic(model, monitor, MODE_ADR if method == "adr" else MODE_KINETIC, **options)
    except NotConvergedError as e:
        if e.stats and not math.isfinite(e.stats.get("residual", 0.0)):
            raise DivergenceError(f"{method}: the state became non-finite ({e}); the load is too large for "
                                  "the body (particle inversion) or the pseudo-time step is unstable",
                                  stats=e.stats) from e
        raise
    check_inversion(model, out["u"], method)
    return StaticResult(method=method, u=out["u"], readout=out["readout"], steps=out["steps"], sim_time=0.0,
                        wall_time=out["wall_time"], residual=out["residual"], readout_change=out["readout_change"],
                        dt=out["dt"], nu_mps=0.0, ramp_time=0.0, history=out["history"],
                        force_evaluations=out["force_evaluations"], iterations=out["steps"], info=out["info"])
