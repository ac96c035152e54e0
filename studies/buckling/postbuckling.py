"""Post-buckling: does HMPS follow a column's post-buckled path beyond its critical load, as the
exact elastica and the SVK FEM of the same body do?

Claim checked: loaded past its critical load, the fixed–free column of ``buckling_columns``
(20 x 20 mm, L = 0.4 m, :func:`studies.scenes.columns.column`) with an imperfection of its first
mode (tip offset 1e-3 L in the x-z plane) follows the stable post-buckled path: P/P_cr against
the tip rotation, the tip deflection and the shortening of the inextensible elastica
(Timoshenko & Gere §2.7, :func:`continuum.stability.elastica_column`) on the arm L_a = L - t/2
(clamp face to the load's centroid), up to 1.5 P_cr (99 degrees).  Each solver is normalised by
its own critical load (linearised buckling of the perfect column, same discretisation), so the
comparison is of the path's shape; the critical loads themselves are compared in
``buckling_columns``.  HMPS, at E_a = 0 (the paper's method) and at Kondo's E_a = E side by side:
Newton–Krylov load steps (:mod:`hmps.analysis.path`: MINRES on a
tracking PARDISO factor; the project's load-stepped NK stops at the knee, see there) and the
dynamic load increment (DLI: the load ramped over 10 periods of the column's first bending mode,
then held; MPS viscosity 500 m/s x l0; at E_a = 0 only).  FEM: HexS2, Newton load steps, h = 10 and 5 mm.  Every
path reports the lowest tangent eigenvalue at every step (:mod:`continuum.monitor`).  In its plane
the imperfect column has no critical point; measured (full set), every path's lowest eigenvalue
falls just below zero from 1.25-1.3 P_cr on (-0.4 to -0.5 % of the unloaded one at 1.5 P_cr) and
the monitor flags it once: the square section bends equally about both axes, so the plane of the
buckled shape is nearly free to turn (which mode it is has not been checked).

    python -m studies run postbuckling [--quick]
"""
import math

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from continuum.stability import elastica_column, elastica_rotation

from ..adapters.tasks_paths import fem_postbuckling, hmps_postbuckling
from ..harness.cases import Case
from ..harness.records import select
from ..harness.regression import FEM_RTOL, HMPS_RTOL, rel
from ..harness.report import save_figure, write_table
from ..scenes.columns import SLAB
from ..settings import KONDO_EA, RE_FACTOR

STUDY = "postbuckling"
LENGTH = 0.4
ARGS = {"length": LENGTH, "supports": "fixed-free", "nonlinear": True}
ARM = LENGTH - SLAB / 2
LOAD_RATIO = 1.5
ANGLES = (30.0, 60.0, 90.0)  # tip rotations [deg] at which the paths are compared with the elastica


def setting(quick: bool) -> dict:
    """HMPS spacings and E_a / E of the load-stepped paths, FEM refinements of h = 10 mm, load steps,
    spacings of the DLI (E_a = 0: ~22 min of explicit steps at 3.33 mm, measured; not repeated
    stabilised)."""
    if quick:
        return {"spacings": (20e-3 / 6,), "eas": (0.0, KONDO_EA), "refines": (1,), "steps": 12, "dli": ()}
    return {"spacings": (20e-3 / 6, 2.5e-3), "eas": (0.0, KONDO_EA), "refines": (1, 2), "steps": 30,
            "dli": (20e-3 / 6,)}


def cases(quick: bool):
    st = setting(quick)
    common = dict(scene="column", scene_args=ARGS, load_ratio=LOAD_RATIO)
    out = [Case(STUDY, fem_postbuckling, dict(common, h=0.01, refine=r, steps=st["steps"])) for r in st["refines"]]
    out += [Case(STUDY, hmps_postbuckling, dict(common, l0=l0, steps=st["steps"], re_factor=RE_FACTOR, ea=ea))
            for l0 in st["spacings"] for ea in st["eas"]]
    out += [Case(STUDY, hmps_postbuckling, dict(common, l0=l0, method="dli", re_factor=RE_FACTOR)) for l0 in st["dli"]]
    return out


def rotation(p) -> float:
    """The tip rotation [rad] of a path record (atan2 of its sin and cos read-outs)."""
    return math.atan2(p["sin_rotation"], 1.0 + p["cos_rotation_change"])


def path_frame(path) -> pd.DataFrame:
    """A path as a frame: P/P_cr, rotation [deg], deflection / L_a, shortening / L_a and the
    elastica's P/P_cr at the same rotation."""
    rows = []
    for p in path:
        a = rotation(p)
        rows.append({"P/P_cr": p["load_ratio"], "rotation [deg]": math.degrees(a), "deflection/L_a": p["tip_z"] / ARM,
                     "shortening/L_a": p["shortening"] / ARM,
                     "elastica P/P_cr": float(elastica_column(a)[0]) if a > 1e-3 else float("nan")})
    return pd.DataFrame(rows)


def at_angle(df: pd.DataFrame, deg: float) -> dict:
    """The path's deviation from the elastica at the rotation ``deg``: the ratio of P/P_cr to the
    elastica's at the same rotation, interpolated between the two states around ``deg``."""
    ok = df["rotation [deg]"].to_numpy()
    if not (np.nanmin(ok) <= deg <= np.nanmax(ok)):
        return {"P/P_cr / elastica": float("nan")}
    ratio = (df["P/P_cr"] / df["elastica P/P_cr"]).to_numpy()
    keep = np.isfinite(ratio)
    return {"P/P_cr / elastica": float(np.interp(deg, ok[keep], ratio[keep]))}


def label(rec) -> str:
    p = rec["params"]
    if "h" in p:
        return f"FEM hexs2 h = {p['h'] / p['refine'] * 1e3:.3g} mm"
    return (f"HMPS {'DLI' if p.get('method') == 'dli' else 'NK'} l0 = {p['l0'] * 1e3:.3g} mm, "
            f"E_a = {p.get('ea', 0.0):g} E")


def summarize(records):
    rows = []
    fem = {r["params"]["refine"]: r["result"]["critical_factor"] for r in select(records, fem_postbuckling)}
    fem_cr = fem[max(fem)] if fem else float("nan")
    for rec in select(records, fem_postbuckling) + select(records, hmps_postbuckling):
        res = rec["result"]
        row = {"solver": label(rec), "P_cr [kN]": res["critical_factor"], "P_cr / FEM P_cr": res["critical_factor"] / fem_cr,
               "wall [s]": rec["wall_time"]}
        if "path" in res:
            df = path_frame(res["path"])
            for deg in ANGLES:
                row[f"P/P_cr / elastica at {deg:g} deg"] = at_angle(df, deg)["P/P_cr / elastica"]
            last = df.iloc[-1]
            row.update({"rotation at 1.5 P_cr [deg]": last["rotation [deg]"],
                        "deflection/L_a at 1.5 P_cr": last["deflection/L_a"],
                        "shortening/L_a at 1.5 P_cr": last["shortening/L_a"],
                        "lowest mu_min": float(np.min(res["stability"]["mu_min"])),
                        "events": len(res["stability"]["events"])})
        else:  # DLI: the held state at 1.5 P_cr
            final = path_frame([res["final"]]).iloc[0]
            row.update({"rotation at 1.5 P_cr [deg]": final["rotation [deg]"],
                        "deflection/L_a at 1.5 P_cr": final["deflection/L_a"],
                        "shortening/L_a at 1.5 P_cr": final["shortening/L_a"]})
        rows.append(row)
    a = elastica_rotation(LOAD_RATIO)
    _, defl, short = elastica_column(a)
    rows.append({"solver": "elastica", "rotation at 1.5 P_cr [deg]": math.degrees(a), "deflection/L_a at 1.5 P_cr": defl,
                 "shortening/L_a at 1.5 P_cr": short})
    return pd.DataFrame(rows)


def elastica_curve(n: int = 200):
    """(rotation [deg], P/P_cr, deflection/L, shortening/L) of the elastica up to 110 degrees."""
    a = np.radians(np.linspace(0.5, 110.0, n))
    ratio, defl, short = elastica_column(a)
    return np.degrees(a), ratio, defl, short


def plot(records):
    deg, ratio, defl, short = elastica_curve()
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.3), sharey=True)
    for ax, x in zip(axes, (deg, defl, short)):
        ax.plot(x, ratio, "-", color="k", lw=2, label="elastica (Timoshenko & Gere §2.7)")
    for rec in select(records, fem_postbuckling) + select(records, hmps_postbuckling):
        res = rec["result"]
        if "path" in res:
            df = path_frame(res["path"])
            for ax, col in zip(axes, ("rotation [deg]", "deflection/L_a", "shortening/L_a")):
                ax.plot(df[col], df["P/P_cr"], "o-" if "FEM" in label(rec) else "s--", ms=3, label=label(rec))
        else:
            h = res["history"]
            axes[1].plot(np.asarray(h["tip_z"]) / ARM, h["load_ratio"], ":", lw=1, label=label(rec) + " (dynamic)")
    axes[0].set(xlabel="tip rotation [deg]", ylabel="P / P_cr (each solver's own)")
    axes[1].set(xlabel="lateral tip deflection / L_a")
    axes[2].set(xlabel="shortening / L_a")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle(f"Fixed–free column L = {LENGTH:g} m, imperfection 1e-3 L: the post-buckled path")
    fig.tight_layout()
    return fig


def plot_stability(records):
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    for rec in select(records, fem_postbuckling) + select(records, hmps_postbuckling):
        st = rec["result"].get("stability")
        if st:
            ax.plot(np.asarray(st["load_factor"]) * LOAD_RATIO, st["mu_min"], "o-", ms=3, label=label(rec))
    ax.axhline(0, color="k", lw=0.8)
    ax.set(xlabel="P / P_cr", ylabel="mu_min (lowest frequency^2 / unloaded)", title="Stability monitor along the path")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return fig


def report(records, quick: bool):
    table = summarize(records)
    parts = [f"{r['solver']}: {r[f'P/P_cr / elastica at {ANGLES[0]:g} deg']:.4f} at {ANGLES[0]:g} deg, "
             f"{r['rotation at 1.5 P_cr [deg]']:.1f} deg at 1.5 P_cr"
             for _, r in table.iterrows() if not pd.isna(r.get(f"P/P_cr / elastica at {ANGLES[0]:g} deg", np.nan))]
    reading = ("P/P_cr over the elastica's at the same tip rotation: " + "; ".join(parts)
               + f". The elastica reaches {table.iloc[-1]['rotation at 1.5 P_cr [deg]']:.1f} deg at 1.5 P_cr.")
    note = ("Column: 20 x 20 mm steel, clear length 0.4 m, fixed-free, load spread over the last 20 mm; imperfection "
            "1e-3 L of each solver's own first mode in the x-z plane; P_cr each solver's own (linearised buckling, same "
            "discretisation). mu_min: the lowest tangent eigenvalue in the mass metric over the unloaded one's.")
    return [write_table(table, STUDY, reading, quick, note),
            save_figure(plot(records), STUDY, reading, quick),
            save_figure(plot_stability(records), f"{STUDY}_stability", reading, quick)]


def regression(records) -> dict:
    table = summarize(records)
    out = {}
    for _, r in table.iterrows():
        if r["solver"] == "elastica":
            continue
        tol = FEM_RTOL if r["solver"].startswith("FEM") else HMPS_RTOL
        out[f"{r['solver']} P_cr/FEM"] = rel(r["P_cr / FEM P_cr"], tol)
        v = r.get(f"P/P_cr / elastica at {ANGLES[0]:g} deg")
        if v is not None and not pd.isna(v):
            out[f"{r['solver']} P/P_cr over elastica at 30 deg"] = rel(v, tol)
    return out
