"""Buckling columns: at which load does a slender steel column buckle, in HMPS and in the converged
FEM of the same body, and how does HMPS's critical load converge with the particle spacing?

Claim checked: HMPS's linearised critical load (the smallest positive factor of ``(K0 + lambda
K_sigma) phi = 0``, :mod:`hmps.analysis.buckling`) converges to the continuum's as l0 -> 0.
Scenes (:mod:`studies.scenes.columns`): a 20 x 20 mm steel column of clear length 0.2, 0.4 and
0.8 m (L/r = 35, 69, 139), fixed–free, pinned–pinned (mean-slab pins) and fixed–fixed (upper
block guided laterally), the axial reference load 1 kN.  Reference: HexS2 FEM of the same body
(:mod:`fem_reference.buckling`), Richardson over h = 10, 5, 3.33 mm with its GCI.  Orientation:
Euler's load and its shear corrections (Engesser, Haringx) on the effective length.  HMPS at
l0 = 4, 3.33, 2.5, 2 mm (5-10 particles across): the ratio to FEM, the observed order and the
Richardson limit of the three finest; the cost of every eigen-solve; at E_a = 0 (the paper's
method) and at Kondo et al.'s E_a = E (:data:`studies.settings.KONDO_EA`) side by side.  The first
modes of the 0.4 m columns are drawn side by side and written as ``.vtu``.

    python -m studies run buckling_columns [--quick]
"""
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from continuum.convergence import richardson
from continuum.errors import InputError, NotConvergedError

from ..adapters.tasks_buckling import FEM_ELEMENT, fem_buckling, hmps_buckling
from ..harness.cases import Case
from ..harness.paths import output_name
from ..harness.records import select
from ..harness.regression import FEM_RTOL, HMPS_RTOL, ORDER_ATOL, absolute, rel
from ..harness.report import once_per_group, save_figure, write_table
from ..scenes.columns import COLUMN_SUPPORTS, LENGTHS, SPACINGS
from ..settings import KONDO_EA, RE_FACTOR

STUDY = "buckling_columns"
FORCE = 1000.0  # the reference load [N]: P_cr = factor x 1 kN
FEM_H = 0.01  # 2, 4, 6 HexS2 elements through the 20 mm section
MODE_LENGTH = 0.4  # the columns whose modes are drawn and written
EAS = (0.0, KONDO_EA)
"""E_a / E of HMPS: the paper's method and the stabilised one."""
SOLVER = {0.0: "hmps", KONDO_EA: "hmps_stabilised"}
"""The name of each E_a's HMPS in file names and labels."""


def setting(quick: bool) -> dict:
    if quick:
        return {"lengths": (0.2, 0.4), "spacings": SPACINGS[:2], "refinements": (1, 2)}
    return {"lengths": LENGTHS, "spacings": SPACINGS, "refinements": (1, 2, 3)}


def _vtu(quick, solver, supports):
    return output_name(quick, "vtu", f"buckling_{supports}_L{MODE_LENGTH:g}_{solver}.vtu")


def cases(quick: bool):
    st = setting(quick)
    out = []
    for supports in COLUMN_SUPPORTS:
        for length in st["lengths"]:
            args = {"length": length, "supports": supports}
            vtu = {"modes_vtu": _vtu(quick, "fem", supports)} if length == MODE_LENGTH else {}
            out.append(Case(STUDY, fem_buckling, dict(scene="column", scene_args=args, h=FEM_H,
                                                      refinements=list(st["refinements"]), element=FEM_ELEMENT,
                                                      **vtu)))
            for ea in EAS:
                for l0 in st["spacings"]:
                    fine = l0 == st["spacings"][-1] and length == MODE_LENGTH
                    vtu = {"modes_vtu": _vtu(quick, SOLVER[ea], supports)} if fine else {}
                    stab = {"ea": ea} if ea else {}  # E_a = 0: the task's default
                    out.append(Case(STUDY, hmps_buckling, dict(scene="column", scene_args=args, l0=l0,
                                                               re_factor=RE_FACTOR, **stab, **vtu)))
    return out


def _ea(record) -> float:
    return record["params"].get("ea", 0.0)


def _fem(records, supports, length):
    return select(records, fem_buckling, supports=supports, length=length)[0]["result"]


def summarize(records):
    """(per-spacing rows, per-scene summary, FEM mesh rows) of the records."""
    rows, summary, meshes = [], [], []
    for supports in COLUMN_SUPPORTS:
        for length in sorted({r["params"]["scene_args"]["length"] for r in select(records, fem_buckling,
                                                                                  supports=supports)}):
            fem = _fem(records, supports, length)
            th = fem["theory"]
            P_fem = fem["lowest"]["value"] * FORCE
            for m in fem["meshes"]:
                meshes.append({"supports": supports, "L [m]": length, "h [mm]": m["h"] * 1e3,
                               "dofs": m["stats"]["n_dof"], "P_cr [kN]": m["factors"][0] * FORCE / 1e3,
                               "eigen-solve [s]": m["stats"]["wall_time"],
                               "factor [s]": m["stats"]["factor_time"], "ARPACK solves": m["stats"]["applications"]})
            for ea in EAS:
                hm = sorted((r for r in select(records, hmps_buckling, supports=supports, length=length)
                             if _ea(r) == ea), key=lambda r: -r["params"]["l0"])
                seq = [(r["params"]["l0"], r["result"]["factors"][0] * FORCE) for r in hm]
                rows += [_row(supports, length, ea, r, P, P_fem, fem, th) for r, (_, P) in zip(hm, seq)]
                if seq:
                    summary.append(_summary_row(supports, length, ea, seq, P_fem, fem, th))
    return pd.DataFrame(rows), pd.DataFrame(summary), pd.DataFrame(meshes)


def _row(supports, length, ea, r, P, P_fem, fem, th) -> dict:
    res = r["result"]
    return {"supports": supports, "L [m]": length, "E_a/E": ea, "l0 [mm]": r["params"]["l0"] * 1e3,
            "particles": res["particles"], "HMPS P_cr [kN]": P / 1e3, "FEM P_cr [kN]": P_fem / 1e3,
            "FEM GCI": fem["lowest"]["gci"], "Euler [kN]": th["P_euler"] / 1e3,
            "Engesser [kN]": th["P_engesser"] / 1e3, "Haringx [kN]": th["P_haringx"] / 1e3,
            "HMPS/FEM": P / P_fem, "FEM/Engesser": P_fem / th["P_engesser"],
            "HMPS eigen-solve [s]": res["stats"]["wall_time"], "HMPS factor [s]": res["stats"]["factor_time"],
            "ARPACK solves": res["stats"]["applications"]}


def _summary_row(supports, length, ea, seq, P_fem, fem, th) -> dict:
    out = {"supports": supports, "L [m]": length, "E_a/E": ea, "K": th["K"], "FEM P_cr [kN]": P_fem / 1e3,
           "FEM GCI": fem["lowest"]["gci"], "FEM order": fem["lowest"]["order"], "FEM/Euler": P_fem / th["P_euler"],
           "FEM/Engesser": P_fem / th["P_engesser"], "FEM/Haringx": P_fem / th["P_haringx"]}
    if seq:
        out["finest HMPS/FEM"] = seq[-1][1] / P_fem
    if len(seq) >= 3:
        h, f = zip(*seq[-3:])
        try:
            fit = richardson(h, f)
            out.update({"observed order": fit.order, "Richardson limit / FEM": fit.value / P_fem,
                        "GCI of the limit": fit.gci_fine, "limit within its GCI of FEM":
                        bool(abs(fit.value - P_fem) <= fit.gci_fine * abs(fit.value))})
        except (InputError, NotConvergedError) as e:
            out["note"] = f"no Richardson estimate: {e}"
    return out


def plot_modes(records):
    """First modes of the 0.4 m columns, HMPS (finest spacing) beside FEM (finest mesh)."""
    fig, axes = plt.subplots(1, len(COLUMN_SUPPORTS), figsize=(12, 4.2), sharey=True)
    for ax, supports in zip(axes, COLUMN_SUPPORTS):
        fem = select(records, fem_buckling, supports=supports, length=MODE_LENGTH)
        hm = [r for r in select(records, hmps_buckling, supports=supports, length=MODE_LENGTH)
              if r["params"].get("modes_vtu")]
        if fem:
            m = fem[0]["result"]["mode"]
            ax.plot(m["w"], m["x"], "-", color="k", label=f"FEM {FEM_ELEMENT} (λ = {fem[0]['result']['lowest']['value']:.1f})")
        for r in hm:
            m = r["result"]["mode"]
            ax.plot(m["w"], m["x"], "s" if _ea(r) else "o", ms=3, mfc="none",
                    label=f"HMPS{_label(_ea(r))} l0 = {r['params']['l0'] * 1e3:.3g} mm "
                          f"(λ = {r['result']['factors'][0]:.1f})")
        ax.set(title=supports, xlabel="lateral mode shape (max 1)")
        ax.axvline(0, color="0.8", lw=0.8)
        ax.legend(fontsize=7, loc="lower right")
    axes[0].set_ylabel("x along the column [m]")
    fig.suptitle(f"First buckling modes of the {MODE_LENGTH:g} m columns (λ: P_cr in kN)")
    fig.tight_layout()
    return fig


def _label(ea) -> str:
    return f" E_a = {ea:.3g} E" if ea else ""


def plot_convergence(rows: pd.DataFrame):
    fig, ax = plt.subplots(figsize=(7.5, 5))
    colours = {}
    for (supports, length, ea), g in rows.groupby(["supports", "L [m]", "E_a/E"], sort=False):
        c = colours.setdefault((supports, length), f"C{len(colours) % 10}")
        ax.plot(g["l0 [mm]"], g["HMPS/FEM"], "s--" if ea else "o-", color=c, mfc="none" if ea else c,
                label=f"{supports} L = {length:g} m{_label(ea)}")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set(xlabel="particle spacing l0 [mm]", ylabel="HMPS P_cr / FEM P_cr",
           title="HMPS critical load against FEM (solid: E_a = 0; dashed: E_a = E)")
    ax.invert_xaxis()
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6, ncol=2)
    return fig


def report(records, quick: bool):
    rows, summary, meshes = summarize(records)
    rows = once_per_group(rows, "FEM GCI", ["supports", "L [m]"])
    parts = [f"{s['supports']} L = {s['L [m]']:g} m{_label(s['E_a/E'])}: HMPS/FEM "
             f"{s.get('finest HMPS/FEM', float('nan')):.3f}"
             + (f", limit/FEM {s['Richardson limit / FEM']:.4f} (order {s['observed order']:.2f})"
                if not pd.isna(s.get("Richardson limit / FEM", np.nan)) else "")
             for _, s in summary.iterrows()]
    reading = ("Critical loads at the finest spacing: " + "; ".join(parts) + ". FEM/Engesser "
               + ", ".join(f"{v:.4f}" for v in summary.loc[summary["E_a/E"] == 0, "FEM/Engesser"]) + ".")
    note = (f"Reference load 1 kN (P_cr = factor x 1 kN). FEM: {FEM_ELEMENT}, h = 10 mm / {list(setting(quick)['refinements'])}, "
            "Richardson of the lowest factor (y and z modes coincide). HMPS: re = 2.1 l0, E_a / E = 0 and "
            f"{KONDO_EA:.4g} (Kondo et al.'s E_a = E), ARPACK on the double-precision PARDISO factor of K0. Times: one eigen-solve (set-up, linear prestress, ARPACK) on one "
            "thread of the 2-core machine.")
    return [write_table(rows, STUDY, reading, quick, note),
            write_table(summary, f"{STUDY}_summary", reading, quick, note),
            write_table(meshes, f"{STUDY}_fem", "FEM critical loads and eigen-solve cost per mesh.", quick, note),
            save_figure(plot_modes(records), f"{STUDY}_modes", reading, quick),
            save_figure(plot_convergence(rows), STUDY, reading, quick)]


def _tag(ea) -> str:
    """A regression name's suffix: E_a = 0 keeps the names it had before the stabilised runs."""
    return " stabilised" if ea else ""


def regression(records) -> dict:
    rows, summary, _ = summarize(records)
    out = {f"{r['supports']} L={r['L [m]']:g} l0={r['l0 [mm]']:.3g}mm hmps/FEM{_tag(r['E_a/E'])}":
           rel(r["HMPS/FEM"], HMPS_RTOL) for _, r in rows.iterrows()}
    for _, s in summary.iterrows():
        if not s["E_a/E"]:
            out[f"{s['supports']} L={s['L [m]']:g} FEM/Engesser"] = rel(s["FEM/Engesser"], FEM_RTOL)
        if not pd.isna(s.get("observed order", np.nan)):
            out[f"{s['supports']} L={s['L [m]']:g} observed order{_tag(s['E_a/E'])}"] = absolute(s["observed order"],
                                                                                           ORDER_ATOL)
    return out
