"""Stabilisation: what the zero-energy-mode stabilisation E_a does to HMPS's answer and its cost, on
continuum_convergence's scenes at E_a / E = 0, 0.01, 0.1 and the value Kondo et al. (2010) recommend.

Question: a user chooses E_a; what does each value cost in accuracy against the continuum (the
converged FEM of the same scene) and in solve time?  Kondo et al. recommend E_a = E in their
convention; in this code's (docs/method.md) that is kappa E with kappa = 2.869 at re = 2.1 l0 and
the eq. 4 weight (:func:`hmps.analysis.stabilization_convention.kondo_factor`, the paired force with
the continuum normaliser: verification_spectrum).  Per scene and E_a: HMPS/FEM at each spacing,
the observed order, Richardson limit and GCI of the finest answer (three spacings,
:mod:`.sequences`), the Newton–Krylov wall time and Krylov iterations.  Spacings: each sequence's
three coarsest (the plate's three; quick: the bar and the short beam at two), so the E_a = 0 orders
here come from the same spacings as the stabilised ones (continuum_convergence quotes the three
finest); the E_a = 0 cases are continuum_convergence's own (one cache).  The H-beam and portal frame
are left out (their finest spacing is 50-60k particles at every E_a).

    python -m studies run verification_stabilisation [--quick]
"""
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from ..adapters.tasks import fem_case, hmps_static
from ..harness.cases import Case
from ..settings import KONDO_EA, RE_FACTOR
from . import continuum_convergence as cc

STUDY = "verification_stabilisation"
EAS = (0.0, 0.01, 0.1, KONDO_EA)
SCENES_RUN = ("bar", "shear guided", "shear free", "beam L=0.04", "beam L=0.08", "beam L=0.16", "torsion", "plate")
QUICK = {"bar": 2, "beam L=0.04": 2}
"""Quick set: the sequences and how many of their coarsest spacings."""


def spacings(name: str, quick: bool) -> tuple:
    s = cc.SEQUENCES[name]
    return s.full[:QUICK[name]] if quick else s.full[:3]


def names(quick: bool):
    return tuple(QUICK) if quick else SCENES_RUN


def cases(quick: bool):
    out = []
    for name in names(quick):
        s = cc.SEQUENCES[name]
        for l0 in spacings(name, quick):
            out.append(cc.hmps_case(s, l0))  # E_a = 0: continuum_convergence's case
            out += [Case(STUDY, hmps_static, dict(cc.hmps_case(s, l0).params, ea=ea)) for ea in EAS if ea]
        out.append(fem_case(cc.STUDY, s.scene, s.args, h=s.fem_h))
    return out


def cost(case) -> float:
    return cc.cost(case)


def summarize(records) -> tuple:
    """(per spacing and E_a, per scene and E_a) tables."""
    rows, summary = [], []
    for ea in EAS:
        r, sm = cc.summarize(records, ea)
        if len(r):
            r.insert(1, "E_a/E", ea)
            sm.insert(1, "E_a/E", ea)
            cost_ = r.groupby("scene", sort=False).agg({"wall [s]": "sum", "Krylov iterations": "sum"})
            sm = sm.join(cost_.rename(columns={"wall [s]": "HMPS wall, all spacings [s]",
                                               "Krylov iterations": "Krylov iterations, all spacings"}), on="scene")
            rows.append(r)
            summary.append(sm)
    cols = ["scene", "E_a/E", "spacings [mm]", "finest HMPS/FEM", "FEM GCI", "observed order", "Richardson limit / FEM",
            "GCI of the finest HMPS", "HMPS wall, all spacings [s]", "Krylov iterations, all spacings", "note"]
    return pd.concat(rows, ignore_index=True), pd.concat(summary, ignore_index=True)[cols]


def plot(summary: pd.DataFrame):
    """|finest HMPS/FEM - 1| and the solve cost against E_a, one line per scene (E_a = 0 drawn at
    1e-3, left of a break)."""
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.8), layout="constrained")
    x0 = 1e-3
    for k, (name, g) in enumerate(summary.groupby("scene", sort=False)):
        x = np.where(g["E_a/E"] > 0, g["E_a/E"], x0)
        m = "osD^v<>ph"[k % 9] + "-"
        a.loglog(x, (g["finest HMPS/FEM"] - 1).abs(), m, label=name)
        b.loglog(x, g["HMPS wall, all spacings [s]"], m, label=name)
    for ax in (a, b):
        ax.axvline(KONDO_EA, color="0.5", ls=":", lw=1)
        ax.text(KONDO_EA, ax.get_ylim()[0], " Kondo et al.", fontsize=8, color="0.4", va="bottom")
        ax.set_xticks([x0, 0.01, 0.1, 1.0])
        ax.set_xticklabels(["0", "0.01", "0.1", "1"])
        ax.set_xlabel("E_a / E (this code's convention)")
        ax.grid(True, which="both", alpha=0.3)
    a.set(ylabel="|HMPS / FEM - 1| at the finest spacing run", title="accuracy against the continuum")
    b.set(ylabel="HMPS wall time over the spacings [s]", title="cost of the Newton–Krylov solves")
    a.legend(fontsize=7, ncol=2)
    return fig


def report(records, quick: bool):
    rows, summary = summarize(records)
    parts = []
    for name, g in summary.groupby("scene", sort=False):
        g = g.set_index("E_a/E")
        err = ", ".join(f"{g.loc[ea, 'finest HMPS/FEM']:.4f}" for ea in EAS if ea in g.index)
        order = ", ".join(f"{v:.2f}" if pd.notna(v) else "-" for v in g["observed order"])
        cost_ = ", ".join(f"{v:.1f}" for v in g["HMPS wall, all spacings [s]"])
        parts.append(f"{name}: HMPS/FEM {err} at l0 = {g['spacings [mm]'].iloc[0].split()[-1]} mm "
                     f"(orders {order}; wall {cost_} s)")
    reading = (f"At E_a / E = 0, 0.01, 0.1 and {KONDO_EA:.3g} (Kondo et al.'s E_a = E): " + "; ".join(parts) + ".")
    note = (f"E_a / E in this code's convention; Kondo et al.'s E_a = E is {KONDO_EA:.4g} E here (re = {RE_FACTOR} l0, "
            "eq. 4 weight; verification_spectrum). HMPS: Newton–Krylov, residual 1e-6, the 'auto' preconditioner. "
            "FEM: continuum_convergence's reference of each scene. Observed order, Richardson limit and GCI of the "
            "finest answer over the spacings shown (three coarsest of each continuum_convergence sequence). Wall: the "
            "sum of the HMPS cases' wall times over those spacings (machine and load dependent).")
    return cc.outputs(STUDY, rows, summary, plot(summary), reading, quick, note)


def regression(records) -> dict:
    return cc.quantities(*summarize(records), tag=lambda r: f" E_a={r['E_a/E']:.4g}")
