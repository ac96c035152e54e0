"""Building members: at which load does a member of a building buckle, the H-section column of the
examples in its weak axis and the fixed-base portal frame in sway, in HMPS and in the converged FEM?

Claim checked: HMPS's linearised critical load (:mod:`hmps.analysis.buckling`) of a member that is a
union of boxes (flanges and web; columns and beam with rigid corners) converges to the continuum's
as l0 -> 0, at E_a = 0 (the paper's method) and at Kondo et al.'s stabilisation E_a = E
(:func:`hmps.analysis.stabilization_convention.kondo_factor`), and finds the same first mode.
Scenes (:mod:`studies.scenes.frames`): ``h_beam_column``, the H-beam of
``examples/h_beam_cantilever.toml`` (flanges 40 x 10 mm, web 10 x 40 mm) clamped in its block and
loaded axially (1 kN) over its end slab; ``portal_sway``, the portal frame of
``examples/portal_frame.toml`` (20 x 20 mm members) under 1 kN down on the beam over each column,
braced out of its plane at beam level.  Reference: the HexS2 FEM of the same body
(:mod:`fem_reference.buckling`), Richardson over h = 10, 5, 3.33 mm with its GCI.  Orientation:
Euler's weak-axis load with K = 2 on the arm from the clamp face to the load slab's centre; the
sway effective-length factor of a fixed-base portal from the slope-deflection stability equation
on the centreline dimensions (:func:`continuum.stability.sway_effective_length`).  Both closed forms
ignore shear and the finite joints of these stocky members (KL/r about 35-40), so the FEM, not the
closed form, is the reference.  HMPS at l0 = 5, 2.5, 1.67 mm (2, 4, 6 particles through a flange;
4, 8, 12 across a frame member): the ratio to FEM, the observed order and the Richardson limit;
which way the first mode moves (weak axis y for the column, sway x for the frame).

    python -m studies run buckling_members [--quick]
"""
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from continuum.convergence import richardson
from continuum.errors import InputError, NotConvergedError

from ..adapters.tasks_buckling import FEM_ELEMENT, fem_scene_buckling, hmps_scene_buckling
from ..harness.cases import Case
from ..harness.paths import output_name
from ..harness.records import select
from ..harness.regression import FEM_RTOL, HMPS_RTOL, ORDER_ATOL, absolute, rel
from ..harness.report import save_figure, write_table
from ..scenes import frames
from ..settings import KONDO_EA, RE_FACTOR

STUDY = "buckling_members"
FORCE = 1000.0  # the scenes' reference load [N] (per column for the frame): P_cr = factor x 1 kN
FEM_H = 0.01  # 1, 2, 3 HexS2 elements through a 10 mm flange; 2, 4, 6 across a 20 mm member
SPACINGS = (5e-3, 2.5e-3, 5e-3 / 3)  # every bound of both scenes a whole number of cells
EAS = (0.0, KONDO_EA)

MEMBERS = {"h_beam_column": frames.h_beam_column, "portal_sway": frames.portal_sway}
"""The scenes by name; each is built with its default 1 kN reference load."""

AXES = {"h_beam_column": 0, "portal_sway": 2}
"""The axis along which a member's mode is drawn: the column's length (x), the frame's height (z)."""

EXPECTED = {"h_beam_column": ("y", "weak-axis flexure"), "portal_sway": ("x", "in-plane sway")}
"""The lateral direction of each member's first mode and its name (the physics the study checks)."""

ORIENTATION = {"h_beam_column": "P_euler_weak", "portal_sway": "P_sway"}
"""The closed-form orientation load of each scene (a key of its ``theory``)."""


def hmps_member_buckling(member: str, l0: float, re_factor: float = RE_FACTOR, ea: float = 0.0,
                         modes_vtu: str = "") -> dict:
    """HMPS critical load factors of building member ``member`` at spacing ``l0``."""
    return hmps_scene_buckling(MEMBERS[member](), l0, re_factor, ea=ea, axis=AXES[member], modes_vtu=modes_vtu)


def fem_member_buckling(member: str, h: float, refinements=(1, 2, 3), element: str = FEM_ELEMENT,
                        modes_vtu: str = "") -> dict:
    """FEM critical load factors of building member ``member`` on meshes ``h / refinements``."""
    return fem_scene_buckling(MEMBERS[member](), h, refinements, element, axis=AXES[member], modes_vtu=modes_vtu)


def setting(quick: bool) -> dict:
    if quick:  # the coarsest spacing only: 2.5 mm costs two minutes per eigen-solve (17k particles)
        return {"spacings": SPACINGS[:1], "refinements": (1, 2)}
    return {"spacings": SPACINGS, "refinements": (1, 2, 3)}


def _vtu(quick, solver, member, ea=0.0):
    tag = "" if ea == 0.0 else "_stabilised"
    return output_name(quick, "vtu", f"{STUDY}_{member}_{solver}{tag}.vtu")


def cases(quick: bool):
    st = setting(quick)
    out = []
    for member in MEMBERS:
        out.append(Case(STUDY, fem_member_buckling, dict(member=member, h=FEM_H, refinements=list(st["refinements"]),
                                                         element=FEM_ELEMENT, modes_vtu=_vtu(quick, "fem", member))))
        for ea in EAS:
            for l0 in st["spacings"]:
                vtu = {"modes_vtu": _vtu(quick, "hmps", member, ea)} if l0 == st["spacings"][-1] else {}
                out.append(Case(STUDY, hmps_member_buckling, dict(member=member, l0=l0, re_factor=RE_FACTOR,
                                                                  ea=ea, **vtu)))
    return out


def direction(mode: dict) -> str:
    """The global axis ('x', 'y' or 'z') closest to a mode line's dominant lateral direction."""
    lateral = [c for c in "xyz" if c != "xyz"[mode["axis"]]]
    return lateral[int(np.argmax(np.abs(mode["direction"])))]


def _mode(result, member) -> dict:
    return dict(result["mode"], axis=AXES[member])


def _limit(seq, P_fem) -> dict:
    """Observed order and Richardson limit of the three finest (l0, P) of a sequence, against FEM."""
    if len(seq) < 3:
        return {}
    h, f = zip(*seq[-3:])
    try:
        fit = richardson(h, f)
    except (InputError, NotConvergedError) as e:
        return {"note": f"no Richardson estimate: {e}"}
    return {"observed order": fit.order, "Richardson limit / FEM": fit.value / P_fem, "GCI of the limit": fit.gci_fine,
            "limit within its GCI of FEM": bool(abs(fit.value - P_fem) <= fit.gci_fine * abs(fit.value))}


def summarize(records):
    """(per-spacing rows, per-member-and-E_a summary) of the records."""
    rows, summary = [], []
    for member in MEMBERS:
        fem_rec = select(records, fem_member_buckling, member=member)
        if not fem_rec:
            continue
        fem = fem_rec[0]["result"]
        th = fem["theory"]
        P_fem = fem["lowest"]["value"] * FORCE
        P_or = th[ORIENTATION[member]]
        base = {"member": member, "FEM P_cr [kN]": P_fem / 1e3, "FEM GCI": fem["lowest"]["gci"],
                "FEM order": fem["lowest"]["order"], "FEM mode": direction(_mode(fem, member)),
                "closed form [kN]": P_or / 1e3, "FEM/closed form": P_fem / P_or}
        for ea in EAS:
            hm = sorted(select(records, hmps_member_buckling, member=member, ea=ea), key=lambda r: -r["params"]["l0"])
            seq = []
            for r in hm:
                res = r["result"]
                P = res["factors"][0] * FORCE
                seq.append((r["params"]["l0"], P))
                rows.append({"member": member, "E_a / E": ea, "l0 [mm]": r["params"]["l0"] * 1e3,
                             "particles": res["particles"], "HMPS P_cr [kN]": P / 1e3, "FEM P_cr [kN]": P_fem / 1e3,
                             "HMPS/FEM": P / P_fem, "HMPS mode": direction(_mode(res, member)),
                             "HMPS eigen-solve [s]": res["stats"]["wall_time"],
                             "ARPACK solves": res["stats"]["applications"]})
            if seq:
                summary.append(dict(base, **{"E_a / E": ea, "finest HMPS/FEM": seq[-1][1] / P_fem},
                                    **_limit(seq, P_fem)))
    return pd.DataFrame(rows), pd.DataFrame(summary)


def plot_modes(records):
    """The first mode of each member along its axis: FEM (finest mesh) and HMPS (finest spacing, both E_a)."""
    fig, axes = plt.subplots(1, len(MEMBERS), figsize=(10, 4.5))
    for ax, member in zip(axes, MEMBERS):
        for r in select(records, fem_member_buckling, member=member):
            m = r["result"]["mode"]
            ax.plot(m["w"], m["x"], "-", color="k", label=f"FEM {FEM_ELEMENT} (P_cr {r['result']['lowest']['value']:.0f} kN)")
        for r in select(records, hmps_member_buckling, member=member):
            if not r["params"].get("modes_vtu"):
                continue
            m, ea = r["result"]["mode"], r["params"]["ea"]
            ax.plot(m["w"], m["x"], "o" if ea == 0 else "s", ms=3, mfc="none",
                    label=f"HMPS l0 = {r['params']['l0'] * 1e3:.3g} mm, E_a/E = {ea:.3g} "
                          f"(P_cr {r['result']['factors'][0]:.0f} kN)")
        lateral, name = EXPECTED[member]
        ax.set(title=f"{member}: {name}", xlabel=f"mode, mean u_{lateral} (max 1)",
               ylabel=f"{'xyz'[AXES[member]]} [m]")
        ax.axvline(0, color="0.8", lw=0.8)
        ax.legend(fontsize=7)
    fig.suptitle("First buckling modes of the building members")
    fig.tight_layout()
    return fig


def plot_convergence(rows: pd.DataFrame):
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for (member, ea), g in rows.groupby(["member", "E_a / E"], sort=False):
        ax.plot(g["l0 [mm]"], g["HMPS/FEM"], "o-" if ea == 0 else "s--", label=f"{member}, E_a/E = {ea:.3g}")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set(xlabel="particle spacing l0 [mm]", ylabel="HMPS P_cr / FEM P_cr",
           title="Building members: HMPS critical load against FEM")
    ax.invert_xaxis()
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return fig


def report(records, quick: bool):
    rows, summary = summarize(records)
    parts = [f"{s['member']} E_a/E = {s['E_a / E']:.3g}: HMPS/FEM {s['finest HMPS/FEM']:.3f}"
             + (f", limit/FEM {s['Richardson limit / FEM']:.4f} (order {s['observed order']:.2f})"
                if not pd.isna(s.get("Richardson limit / FEM", np.nan)) else "")
             for _, s in summary.iterrows()]
    fem = summary.drop_duplicates("member")
    reading = ("Critical loads at the finest spacing: " + "; ".join(parts) + ". FEM/closed form "
               + ", ".join(f"{m} {v:.3f} (first mode along {d})" for m, v, d in
                           zip(fem["member"], fem["FEM/closed form"], fem["FEM mode"])) + ".")
    note = (f"Reference load 1 kN (per column for the frame). FEM: {FEM_ELEMENT}, h = 10 mm / "
            f"{list(setting(quick)['refinements'])}, Richardson of the lowest factor. HMPS: re = {RE_FACTOR} l0, "
            f"E_a / E = 0 and {KONDO_EA:.4g} (Kondo et al.'s E_a = E), ARPACK on the double-precision PARDISO factor "
            "of K0. Times: one eigen-solve on one thread of the 2-core machine.")
    return [write_table(rows, STUDY, reading, quick, note),
            write_table(summary, f"{STUDY}_summary", reading, quick, note),
            save_figure(plot_modes(records), f"{STUDY}_modes", reading, quick),
            save_figure(plot_convergence(rows), STUDY, reading, quick)]


def regression(records) -> dict:
    rows, summary = summarize(records)
    out = {f"{r['member']} ea={r['E_a / E']:.3g} l0={r['l0 [mm]']:.3g}mm hmps/FEM": rel(r["HMPS/FEM"], HMPS_RTOL)
           for _, r in rows.iterrows()}
    for _, s in summary.drop_duplicates("member").iterrows():
        out[f"{s['member']} FEM/closed form"] = rel(s["FEM/closed form"], FEM_RTOL)
    for _, s in summary.iterrows():
        if not pd.isna(s.get("observed order", np.nan)):
            out[f"{s['member']} ea={s['E_a / E']:.3g} observed order"] = absolute(s["observed order"], ORDER_ATOL)
    return out
