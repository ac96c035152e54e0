"""Task functions of the ``lee_frame`` study: Lee's frame (:func:`studies.scenes.frames.lee_frame`)
along its load path through the first limit point and into the snap-back, by the SVK FEM and by
HMPS (arc-length continuation, :mod:`continuum.continuation`, each state monitored,
:mod:`continuum.monitor`), and by the HMPS dynamic load increment loaded past the limit load.

Every arc-length state gives one row of :func:`studies.adapters.path_trace.trace` (load factor, arc
length, the load slab's read-outs ``down`` and ``across`` [m], the monitor's ``mu_min`` and the count
of negative tangent eigenvalues); the result's ``force`` [N] is the load at load factor 1.  A path stops
``until`` "limit": once the load has fallen ``drop`` (relative) below its maximum, or "snap-back":
once ``down`` has fallen ``drop`` (relative) below its maximum after the load maximum.
"""
import math

import numpy as np

from continuum.errors import DivergenceError
from hmps.static import solve_static

from ..harness.progress import current as current_progress
from ..scenes.columns import whole_cells
from ..scenes.frames import lee_frame
from . import run_fem, run_hmps
from .path_trace import trace

UNTIL = ("limit", "snap-back")


def stop_rule(until: str, drop: float):
    """``stop(load_factor, values)`` of a Lee's-frame path (module docstring) on the read-outs ``values``."""
    if until not in UNTIL:
        raise ValueError(f"until: choose one of {UNTIL}, got {until!r}")
    seen = {"lam": -math.inf, "down": -math.inf, "passed": False}

    def stop(lam, values):
        down = values["down"]
        seen["passed"] |= lam < (1.0 - drop) * seen["lam"]
        seen["lam"], seen["down"] = max(seen["lam"], lam), max(seen["down"], down)
        if until == "limit":
            return seen["passed"]
        return seen["passed"] and down < (1.0 - drop) * seen["down"]
    return stop


def _force(sc) -> float:
    return -float(sc.loads[0].force[2])


def _result(sc, traced, size: dict) -> dict:
    rows, stability, stats = traced
    return {"path": rows, "events": stability["events"], "stats": stats, "force": _force(sc), "theory": sc.theory,
            **size}


def fem_lee(scene_args: dict, h: float, element: str = "hexs2", refine: int = 1, ds: float = 0.02,
            until: str = "snap-back", drop: float = 0.02, max_steps: int = 200) -> dict:
    """SVK FEM arc-length path of Lee's frame (``scene_args`` of :func:`lee_frame`) on the mesh
    ``h / refine``; first arc length ``ds`` [m] (RMS of the unknowns, adapted)."""
    sc = lee_frame(**scene_args)
    model = run_fem.build_model(sc, h, element, refine)
    traced = trace("fem", model, lambda u: run_fem.read(model, sc, u), stop_rule(until, drop), ds, max_steps, sc.name)
    return _result(sc, traced, {"n_dof": int(model.n_dof)})


def hmps_lee(scene_args: dict, l0: float, ea: float = 0.0, re_factor: float = 2.1, ds: float = 0.02,
             until: str = "snap-back", drop: float = 0.02, max_steps: int = 200) -> dict:
    """HMPS Newton–Krylov arc-length path of Lee's frame at spacing ``l0``, stabilisation ``ea``
    (in units of E; 0 is the paper's method); otherwise as :func:`fem_lee`."""
    sc = lee_frame(**scene_args)
    whole_cells(sc, l0)
    model = run_hmps.build_model(sc, l0, re_factor, ea=ea)
    traced = trace("hmps", model, lambda x: run_hmps.read(model, sc, np.reshape(x, (-1, 3))), stop_rule(until, drop),
                   ds, max_steps, sc.name)
    return _result(sc, traced, {"particles": int(model.n)})


def member_period(sc, length: float) -> float:
    """Period [s] of the first bending mode of one member pinned at both ends (Euler–Bernoulli,
    ``T = 2 L^2 / pi sqrt(rho A / EI)``): the time scale of the dynamic load increment's ramp
    (an order of magnitude of the frame's own lowest period, which is longer)."""
    w, d = sc.size[1], sc.body.boxes[1].hi[2] - sc.body.boxes[1].lo[2]
    EI, rhoA = sc.material.E * w * d ** 3 / 12, sc.material.rho * w * d
    return 2.0 * length ** 2 / math.pi * math.sqrt(rhoA / EI)


def hmps_lee_dli(scene_args: dict, l0: float, load: float, ea: float = 0.0, re_factor: float = 2.1,
                 ramp_periods: float = 5.0, nu_per_l0: float = 500.0, history_points: int = 400) -> dict:
    """The HMPS dynamic load increment on Lee's frame: the load ramped to ``load`` (P L^2 / EI, the
    frame's load unit ``theory["EI_over_L2"]``) over ``ramp_periods`` member periods
    (:func:`member_period`), then held; viscosity ``nu_per_l0 l0``.

    Under load control a run loaded past the limit load cannot stay on the path: it either comes to
    rest on a remote branch or blows up.  Both are outcomes of the experiment, recorded as such:
    ``outcome`` "settled" (the history of the load and of ``down`` against time, the settled
    state's read-outs) or "diverged" (the run stopped with the integrator's diagnosis, a particle
    inverted or the state non-finite: its message, the step and time it stopped and the load then;
    no settled state).  A run that neither settles nor blows up within its step budget raises
    :class:`~continuum.errors.NotConvergedError` as any static solve."""
    sc = lee_frame(**scene_args)
    whole_cells(sc, l0)
    model = run_hmps.build_model(sc, l0, re_factor, ea=ea)
    peak = load * sc.theory["EI_over_L2"]
    model.fext *= peak / _force(sc)
    mon = run_hmps.displacement_monitor(model, sc.readouts["down"])
    ramp = ramp_periods * member_period(sc, scene_args.get("length", 1.2))
    common = {"peak": peak, "ramp_time": ramp, "particles": int(model.n), "theory": sc.theory}
    try:
        res = solve_static(model, mon, method="dli", ramp_time=ramp, nu_mps=nu_per_l0 * l0,
                           progress=current_progress())
    except DivergenceError as exc:
        stats = dict(exc.stats or {})
        t = float(stats.get("t", math.nan))
        return {"outcome": "diverged", "diagnosis": str(exc), "stopped_at": {"step": stats.get("steps"), "t": t,
                "load": peak * min(t / ramp, 1.0)}, **common}
    k = np.unique(np.linspace(0, len(res.history) - 1, history_points).astype(int))
    t = (k + 1) * res.dt
    final = run_hmps.read(model, sc, res.u)
    return {"outcome": "settled", "history": {"t": t.tolist(), "load": (peak * np.minimum(t / res.ramp_time, 1.0)).tolist(),
                                              "down": (-np.asarray(res.history)[k]).tolist()},
            "final": {k_: float(v) for k_, v in final.items()}, "stats": res.stats, **common}
