"""``compare`` of a scene file with ``[run] analysis = "path"``: the load path of the member by
arc-length continuation, in HMPS and in the SVK FEM, through its limit points.

The loads of the file are the reference load; the load factor lambda scales them.  Both solvers
follow the equilibrium path by Crisfield's arc-length method (:func:`studies.adapters.path_trace.trace`:
HMPS :mod:`hmps.analysis.path`, Newton–Krylov; FEM :mod:`fem_reference.paths`, SVK) from the
unloaded state until the read-out ``[run.path] readout`` reaches ``until``, recording at every
converged state the load factor, the arc length, every read-out, the tangent's lowest
eigenvalue (the stability monitor, :mod:`continuum.monitor`: it changes sign at a limit point or
a bifurcation) and the count of negative ones.  HMPS runs at every spacing of the file (E_a = 0, re of the file), the FEM on
every mesh ``h / refinements``.  A run that does not reach ``until`` within ``max_steps`` steps,
or whose arc length stalls, fails with its statistics (steps, load factor, arc length reached):
no partial path is reported as done.  Written under ``<reports>/user/<name>/``: ``path.csv`` (every
state of every run), ``path_summary.csv`` / ``.md`` (per run: the first limit point's load factor
from the parabola through the discrete maximum, the read-out there, HMPS/FEM against the finest
mesh, the monitor's events, the cost) and ``path.png`` (load factor against the read-out).
"""
import math

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from ..adapters import run_fem, run_hmps
from ..adapters.path_trace import first_limit, trace
from ..harness.cases import Case
from ..harness.records import select
from ..harness.report import save_figure, write_table
from ..scenes import SCENES
from ..scenes.file_reader import json_content


def _until(name: str, until: float):
    """The stop rule: the read-out ``name`` has reached ``until`` (in the direction of its sign)."""
    return lambda lam, values: math.copysign(1.0, until) * values[name] >= abs(until)


def _result(traced, size: dict) -> dict:
    rows, stability, stats = traced
    return {"path": rows, "stability": stability, "stats": stats, **size}


def hmps_file_path(scene_args: dict, l0: float, re_factor: float, readout: str, until: float, ds: float,
                   max_steps: int) -> dict:
    """HMPS arc-length path of the file's scene at spacing ``l0`` until ``readout`` reaches ``until``."""
    sc = SCENES["file"](**scene_args)
    model = run_hmps.build_model(sc, l0, re_factor)
    traced = trace("hmps", model, lambda x: run_hmps.read(model, sc, x.reshape(-1, 3)), _until(readout, until), ds,
                   max_steps, sc.name, show=readout)
    return _result(traced, {"particles": model.n})


def fem_file_path(scene_args: dict, h: float, refine: int, element: str, readout: str, until: float, ds: float,
                  max_steps: int) -> dict:
    """SVK FEM arc-length path of the file's scene on the mesh ``h / refine`` (as :func:`hmps_file_path`)."""
    sc = SCENES["file"](**scene_args)
    model = run_fem.build_model(sc, h, element, refine)
    traced = trace("fem", model, lambda u: run_fem.read(model, sc, u), _until(readout, until), ds, max_steps, sc.name,
                   show=readout)
    return _result(traced, {"n_dof": int(model.n_dof)})


def cases(content: dict, scene, spec, study: str) -> list:
    """HMPS at every spacing (coarsest first), then the FEM on every mesh."""
    p = spec.path
    common = dict(scene_args={"content": json_content(content)}, readout=p.readout, until=p.until, ds=p.ds,
                  max_steps=p.max_steps)
    out = [Case(study, hmps_file_path, dict(common, l0=l0, re_factor=spec.re_factor)) for l0 in spec.spacings]
    out += [Case(study, fem_file_path, dict(common, h=spec.fem_h, refine=r, element=spec.element))
            for r in spec.refinements]
    return out


def _run_row(r, solver: str, readout: str) -> dict:
    res = r["result"]
    lim = first_limit(res["path"])
    p = r["params"]
    mu = [s["mu_min"] for s in res["path"]]
    return {"solver": solver, "l0 or h [mm]": (p["l0"] if solver == "HMPS" else p["h"] / p["refine"]) * 1e3,
            "size": res.get("particles", res.get("n_dof")), "steps": len(res["path"]),
            "first limit load factor": lim["load_factor"] if lim else math.nan,
            f"{readout} at the limit": lim["state"][readout] if lim else math.nan,
            "final load factor": res["path"][-1]["load_factor"], f"final {readout}": res["path"][-1][readout],
            "lowest mu_min": min(mu) if mu else math.nan, "monitor events": len(res["stability"]["events"]),
            "wall time [s]": r["wall_time"]}


def summarize(spec, records) -> tuple:
    """(every state of every run, one row per run) of the path ``records`` (:func:`cases`)."""
    readout = spec.path.readout
    runs = [("HMPS", r) for r in sorted(select(records, hmps_file_path), key=lambda r: -r["params"]["l0"])]
    runs += [("FEM", r) for r in sorted(select(records, fem_file_path), key=lambda r: r["params"]["refine"])]
    states, summary = [], []
    for solver, r in runs:
        row = _run_row(r, solver, readout)
        summary.append(row)
        for k, s in enumerate(r["result"]["path"]):
            states.append({"solver": solver, "l0 or h [mm]": row["l0 or h [mm]"], "step": k + 1, **s})
    summary = pd.DataFrame(summary)
    fem = summary[summary["solver"] == "FEM"]
    ref = fem["first limit load factor"].iloc[-1] if len(fem) else math.nan
    summary["limit HMPS/FEM (finest mesh)"] = np.where(summary["solver"] == "HMPS",
                                                       summary["first limit load factor"] / ref, math.nan)
    return pd.DataFrame(states), summary


def plot(scene, spec, states: pd.DataFrame):
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    readout = spec.path.readout
    for (solver, size), g in states.groupby(["solver", "l0 or h [mm]"], sort=False):
        ax.plot(g[readout], g["load_factor"], "-" if solver == "FEM" else "o-", ms=3,
                label=f"{solver} {'l0' if solver == 'HMPS' else 'h'} = {size:.3g} mm")
    ax.axhline(0.0, color="0.7", lw=0.8)
    ax.set(xlabel=f"read-out {readout}", ylabel="load factor (times the file's loads)",
           title=f"{scene.name}: arc-length load path")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def report(scene, spec, records, folder) -> list:
    states, summary = summarize(spec, records)
    parts = [f"{s['solver']} {s['l0 or h [mm]']:.3g} mm: {s['first limit load factor']:.4g}"
             for _, s in summary.iterrows() if not pd.isna(s["first limit load factor"])]
    reading = (f"{scene.name}: first limit load factor (times the file's loads) " + ("; ".join(parts) if parts else
               f"none: the load factor rose all the way to {spec.path.readout} = {spec.path.until:g}") + ".")
    note = (f"Crisfield arc-length (first arc length {spec.path.ds:.3g} m, RMS displacement change, adapted), until "
            f"{spec.path.readout} = {spec.path.until:g}. HMPS: Newton–Krylov, re = {spec.re_factor:g} l0, E_a = 0. FEM: SVK "
            f"{spec.element}. Limit load: the parabola through the first discrete maximum of the load factor and its "
            "neighbours. mu_min: the tangent's lowest eigenvalue over the unloaded one's (negative: unstable state).")
    if scene.claim:
        note = f"Claim: {scene.claim}. " + note
    return [write_table(states, "path", reading, False, note, folder=folder),
            write_table(summary, "path_summary", reading, False, note, folder=folder),
            save_figure(plot(scene, spec, states), "path", reading, False, folder=folder)]
