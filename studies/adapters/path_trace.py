"""One monitored arc-length load path of a built model, by either solver, as rows of read-outs: the
body of the arc-length tasks of the ``lee_frame`` study (:mod:`.tasks_lee`) and of scene files with
``analysis = "path"`` (:mod:`studies.user.path`).

:func:`trace` follows the path (HMPS :func:`hmps.analysis.path.run_path`, Newton–Krylov; FEM
:func:`fem_reference.paths.run_path`, SVK; Crisfield's arc length, :mod:`continuum.continuation`)
from the unloaded state until ``stop_at(load_factor, values)`` says so for the read-outs ``values``
of the last converged state.  Every converged state gives one row:

* ``load_factor``: the multiple of the model's loads;
* ``arc_length``: the cumulative arc length (the RMS change of the unknowns) [m];
* every read-out of ``read(u)``;
* ``mu_min``: the stability monitor's tangent eigenvalue (:mod:`continuum.monitor`: the lowest in
  the mass metric over the unloaded state's; negative past a critical point);
* ``negative``: the count of negative tangent eigenvalues (FEM: the factor's inertia; HMPS: 0 where
  the tracked Cholesky passed, else the LDL^T count on the free DOFs, an upper bound on the
  admissible space: :class:`hmps.analysis.tangent_monitor.HmpsStability`).

:func:`first_limit`: the first limit point of such rows (the first local maximum of the load
factor, refined by the parabola through it and its neighbours; a global maximum after a snap-back
would be a later one).
"""
from continuum.continuation import limit_point
from fem_reference.paths import run_path as fem_run_path
from hmps.analysis.path import run_path as hmps_run_path

from ..harness.progress import current as current_progress

SOLVERS = {"hmps": hmps_run_path, "fem": fem_run_path}


def trace(solver: str, model, read, stop_at, ds: float, max_steps: int, name: str, show: str | None = None):
    """``(rows, stability, stats)`` of the arc-length path of ``model`` by ``solver`` ("hmps" | "fem"):
    ``read(u)`` the read-outs of a state (HMPS: flat 3n; FEM: every dof), ``stop_at(load_factor,
    values)`` the end of the path, first arc length ``ds`` [m], at most ``max_steps`` steps; the rows
    as the module docstring says, the monitor's record and the solver's statistics.  Every state is
    reported to the harness's progress line (with the read-out ``show``, if given)."""
    values = []
    report = current_progress()
    size = f"{model.n} particles" if solver == "hmps" else f"{model.n_dof} dofs"

    def record(lam, u):
        values.append({k: float(v) for k, v in read(u).items()})
        if report is not None:
            shown = {show: f"{values[-1][show]:.4g}"} if show else {}
            report({"method": f"{solver.upper()} arc-length, {size}", "load_factor": float(lam),
                    "steps": len(values), "budget": max_steps, **shown})
    path, stability, stats = SOLVERS[solver](model, "arc-length", ds=ds, stop=lambda lam, u: stop_at(lam, values[-1]),
                                             max_steps=max_steps, record=record, name=name)
    rows = [{"load_factor": float(lam), "arc_length": float(arc), **v, "mu_min": float(mu), "negative": int(neg)}
            for lam, arc, v, mu, neg in zip(path.load_factors, path.arc, values, stability["mu_min"],
                                            stability["negative_eigenvalues"])]
    return rows, stability, stats


def first_limit(rows: list) -> dict | None:
    """The first limit point of a path: the first state whose load factor exceeds both neighbours'
    (refined by the parabola through the three, :func:`continuum.continuation.limit_point`), with the
    read-outs of that state and its index; None if the load factor never falls."""
    lam = [r["load_factor"] for r in rows]
    for k in range(1, len(lam) - 1):
        if lam[k] > lam[k - 1] and lam[k] >= lam[k + 1]:
            value, arc = limit_point([r["arc_length"] for r in rows], lam, k)
            return {"load_factor": value, "arc_length": arc, "state": rows[k], "index": k}
    return None
