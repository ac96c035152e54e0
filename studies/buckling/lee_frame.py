"""Lee's frame: does HMPS follow a frame's load path through its first limit point and into the
snap-back, as the SVK FEM of the same body does, and what does the dynamic load increment do there?

Claim checked: arc-length continuation (Crisfield, :mod:`continuum.continuation`) of HMPS
(Newton–Krylov, :mod:`hmps.analysis.path`; E_a = 0, the paper's method) passes the first limit
point of Lee's frame (Lee, Manuel & Rossow 1968; :func:`studies.scenes.frames.lee_frame`: two
steel members at a right angle, section 20 mm deep in the plane and 30 mm wide, mean-slab hinge
pins, the load L/5 from the corner) at the limit load of the SVK FEM of the same body (HexS2),
and follows the falling branch until the load point's downward displacement reverses (the
snap-back).  Per solver and discretisation: the first limit load (the parabola through the load
factor's discrete maximum along the arc length), the read-outs there, the snap-back point (the
maximum of ``down``), the first state at which the stability monitor's eigenvalue changes sign,
and HMPS's limit load over FEM's.  Orientation: beam models put the limit load at P L^2 / EI =
18.5 (marked in the figure).  Quick: a small frame (members L = 0.15 m, load at L/5, the same
section: L/d = 7.5) through the limit point only, FEM HexS2 h = 10 mm and HMPS l0 = 5 mm (E_a = 0
and E), and the dynamic load increment of the stabilised model just below and just past its limit.
Full: the small frame, a short one (L = 0.3 m, L/d = 15) and the frame itself (L = 1.2 m) by FEM
(HexS2 h = 10 mm, 2 x 3 elements over the section, and Hex2 on the same mesh as the element
check), HMPS l0 = 5 mm at E_a = 0 and E on the small frame and at E_a = 0 on the short one, each
through the snap-back (the frame itself is not run by HMPS: at l0 = 10 mm, 2 particles over the depth
and 1452 particles, its first 4 arc-length steps took 73 s here, ~100 MINRES iterations a solve, so
~20 min to the snap-back for an answer two particles deep; at 5 mm, 11.6k particles, minutes a step); HMPS's spacing convergence on the small frame (:data:`REFINE`: l0 = 10, 5 and 3.33 mm,
2, 4 and 6 particles over the depth, both E_a, through the limit point): the observed order of
the limit load and its Richardson limit over FEM's; and the FEM's own mesh error there (HexS2
at h = 5 mm beside 10 mm, through the limit point).

What the dynamic load increment (:func:`studies.adapters.tasks_lee.hmps_lee_dli`: the load ramped
over 5 member periods, then held) does at the limit point: on the small frame at l0 = 5 mm, both
E_a, loaded to just below and just past the static limit of the same model (:data:`DLI_LOADS`).
Below, it should settle on the arc-length path (its ``down`` over the path's at the same load);
past it, load control cannot stay on the path, and the run either settles on a remote branch or
blows up (an outcome of the experiment, recorded with the integrator's diagnosis).

The 3-D frame is not only an in-plane problem: on the in-plane path the FEM tangent gets a
negative eigenvalue of an out-of-plane (u_y) mode before the in-plane limit point (measured,
HexS2 h = 10 mm, L = 1.2 m: at ~50 kN against the limit at 54.1 kN; the factor's inertia counts
one negative eigenvalue there and two past the limit).  The paths stay in the plane by symmetry
(nothing loads the out-of-plane mode), so they are the in-plane benchmark; the monitor reports
the lowest eigenvalue, whichever mode's it is (the count of negative ones beside it).

    python -m studies run lee_frame [--quick]
"""
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from continuum.continuation import limit_point
from continuum.convergence import fit_order, richardson
from continuum.monitor import MU_TOL

from ..adapters.path_trace import first_limit
from ..adapters.tasks_lee import fem_lee, hmps_lee, hmps_lee_dli
from ..harness.cases import Case
from ..harness.records import select
from ..harness.regression import FEM_RTOL, HMPS_RTOL, absolute, count, rel
from ..harness.report import save_figure, write_table
from ..settings import KONDO_EA, RE_FACTOR

STUDY = "lee_frame"
SMALL = {"length": 0.15, "load_at": 0.03}
SHORT = {"length": 0.3, "load_at": 0.06}
FULL = {"length": 1.2, "load_at": 0.24}
BEAM_LIMIT = 18.5  # P L^2 / EI at the first limit point of beam models (orientation only)
DLI_LOADS = {0.0: (10.6, 11.7), KONDO_EA: (17.5, 19.3)}
"""Loads P L^2 / EI of the HMPS dynamic load increment on the small frame at l0 = 5 mm, per E_a / E:
0.95 and 1.05 times the static (arc-length) limit of the same model, measured 11.18 (E_a = 0)
and 18.41 (E_a = E), rounded to three digits: one run just below the limit point, one just past it.
The report gives each run's load over the static limit of its records."""
REFINE = (1e-2, 1e-2 / 3)
"""Further HMPS spacings of the small frame (beside 5 mm), through the limit point only: 2, 4 (the
5 mm level) and 6 particles over the 20 mm depth, the spacings that divide the depth, the width,
the members and the load's distance from the corner; 2.5 mm (8 over the depth, 12.3k particles)
took more than 14 min for its first 4 arc-length steps here (measured) and is not run."""
DEPART = 0.05
"""The dynamic path has left the static one where its ``down`` differs from the static ``down`` at the
same load by more than this fraction of the static ``down`` at the limit (on the ramp)."""


def setting(quick: bool) -> dict:
    """Frames of the FEM, the FEM (element, h), HMPS (frame, l0, E_a / E), the stop criterion, and
    beside them: HMPS spacings and FEM meshes (frame, element, h, refine) through the limit only, the
    dynamic load increments (E_a / E -> loads)."""
    if quick:
        return {"frames": (SMALL,), "fem": (("hexs2", 0.01),), "hmps": ((SMALL, 5e-3, 0.0), (SMALL, 5e-3, KONDO_EA)),
                "until": "limit", "dli": {KONDO_EA: DLI_LOADS[KONDO_EA]}}
    return {"frames": (SMALL, SHORT, FULL), "fem": (("hexs2", 0.01), ("hex2", 0.01)),
            "hmps": ((SMALL, 5e-3, 0.0), (SMALL, 5e-3, KONDO_EA), (SHORT, 5e-3, 0.0)), "until": "snap-back",
            "refine": tuple((SMALL, l0, ea) for l0 in REFINE for ea in (0.0, KONDO_EA)),
            "fem_refine": ((SMALL, "hexs2", 0.01, 2),),
            "dli": DLI_LOADS}


def cases(quick: bool):
    st = setting(quick)
    out = [Case(STUDY, fem_lee, dict(scene_args=args, h=h, element=element, ds=0.02 * args["length"], until=st["until"]))
           for args in st["frames"] for element, h in st["fem"]]
    out += [Case(STUDY, hmps_lee, dict(scene_args=args, l0=l0, ea=ea, re_factor=RE_FACTOR, ds=0.02 * args["length"],
                                       until=st["until"])) for args, l0, ea in st["hmps"]]
    out += [Case(STUDY, hmps_lee, dict(scene_args=args, l0=l0, ea=ea, re_factor=RE_FACTOR, ds=0.02 * args["length"],
                                       until="limit")) for args, l0, ea in st.get("refine", ())]
    out += [Case(STUDY, fem_lee, dict(scene_args=args, h=h, element=element, refine=refine, ds=0.02 * args["length"],
                                      until="limit")) for args, element, h, refine in st.get("fem_refine", ())]
    out += [Case(STUDY, hmps_lee_dli, dict(scene_args=SMALL, l0=5e-3, load=load, ea=ea, re_factor=RE_FACTOR))
            for ea, loads in st["dli"].items() for load in loads]
    return out


def cost(case) -> float:
    """Seconds, measured on the shared 2-core machine: an arc-length step of FEM ~4 s on the frame
    itself (29.9k dofs), 2.5 s on the short frame; HMPS ~5 s on the small frame (1536 particles),
    estimated 4 x that on the short one, ~30 s at l0 = 3.33 mm (5184 particles; 4 steps measured)."""
    L = case.params["scene_args"]["length"]
    per_step = (4.0 * L / 1.2 + 2.0) * case.params.get("refine", 1) ** 3 if case.task is fem_lee else 5.0 * (L / 0.15) ** 2 * (5e-3 / case.params["l0"]) ** 4.5
    return 45.0 if case.task is hmps_lee_dli else per_step * (70 if case.params.get("until") == "snap-back" else 20)


def label(rec) -> str:
    p = rec["params"]
    L = p["scene_args"]["length"]
    if "h" in p:
        return f"FEM {p['element']} h = {p['h'] / p.get('refine', 1) * 1e3:g} mm, L = {L:g} m"
    dli = " DLI" if "load" in p else ""  # the dynamic load increment's parameters hold its load
    return f"HMPS{dli} l0 = {p['l0'] * 1e3:g} mm, E_a = {p['ea']:g} E, L = {L:g} m"


def path_frame(res) -> pd.DataFrame:
    """The rows of a path (:func:`studies.adapters.path_trace.trace`) with the load ``P [N]``."""
    df = pd.DataFrame(res["path"])
    df["P [N]"] = df["load_factor"] * res["force"]
    return df


def _at(df, arc, col):
    return float(np.interp(arc, df["arc_length"], df[col]))


def landmarks(df: pd.DataFrame) -> dict:
    """The first limit point (:func:`~studies.adapters.path_trace.first_limit`: the first local load
    maximum), the snap-back point (the ``down`` maximum after it), the first state the monitor's
    eigenvalue is negative and the counts of negative eigenvalues along a path (:func:`path_frame`)."""
    out = {}
    lim = first_limit(df.to_dict("records"))
    if lim is not None:
        force = float(df["P [N]"].iloc[lim["index"]] / df["load_factor"].iloc[lim["index"]])
        k = lim["index"]
        out.update({"limit load [N]": lim["load_factor"] * force, "down at limit [m]": _at(df, lim["arc_length"], "down"),
                    "across at limit [m]": _at(df, lim["arc_length"], "across")})
        j = int(np.argmax(df["down"].to_numpy()[k:])) + k
        if j > k and j < len(df) - 1:
            snap = limit_point(df["arc_length"], df["down"], j)
            out.update({"snap-back down [m]": snap[0], "load at snap-back [N]": _at(df, snap[1], "P [N]"),
                        "across at snap-back [m]": _at(df, snap[1], "across")})
    neg = np.flatnonzero(df["mu_min"].to_numpy() < -MU_TOL)
    if neg.size:
        out["load at first mu_min < 0 [N]"] = float(df["P [N]"].iloc[neg[0]])
    cross = np.flatnonzero(np.diff(df["negative"].to_numpy()) > 0)
    out["negative eigenvalues at the end"] = int(df["negative"].iloc[-1])
    out["loads where one more eigenvalue is negative [N]"] = ", ".join(f"{df['P [N]'].iloc[c + 1]:.4g}" for c in cross)
    return out


def summarize(records) -> pd.DataFrame:
    rows = []
    for rec in select(records, fem_lee) + select(records, hmps_lee):
        res = rec["result"]
        df = path_frame(res)
        EI_L2 = res["theory"]["EI_over_L2"]
        p = rec["params"]
        row = {"solver": label(rec), "L [m]": p["scene_args"]["length"],
               "spacing [mm]": 1e3 * (p["h"] / p.get("refine", 1) if "h" in p else p["l0"]), "E_a / E": p.get("ea"),
               "size": res.get("n_dof", res.get("particles")), **landmarks(df), "steps": len(df),
               "wall [s]": rec["wall_time"]}
        row["limit P L^2/EI"] = row.get("limit load [N]", np.nan) / EI_L2
        rows.append(row)
    table = pd.DataFrame(rows)
    if not len(table):
        return table
    for L in table["L [m]"].unique():
        here = table["L [m]"] == L
        fem = table[here & table["solver"].str.startswith("FEM hexs2")].sort_values("spacing [mm]")
        ref = float(fem["limit load [N]"].iloc[0]) if len(fem) and "limit load [N]" in fem else np.nan
        table.loc[here, "limit / FEM hexs2"] = table.loc[here, "limit load [N]"] / ref  # the finest HexS2 mesh
    return table


def static_of(records, rec):
    """The HMPS arc-length record of the same frame, spacing and E_a as the record ``rec`` (None if none)."""
    p = rec["params"]
    same = [r for r in select(records, hmps_lee, length=p["scene_args"]["length"], l0=p["l0"])
            if r["params"]["ea"] == p["ea"]]
    return same[0] if same else None


def dli_summary(records) -> pd.DataFrame:
    """Per dynamic load increment: its load over the static limit of the same model (HMPS
    arc-length, same frame, spacing and E_a), the outcome, where it settled and the static ``down`` at
    the same load (below the limit: the rising branch interpolated linearly in the load), and where its
    ``down`` left the static path (:data:`DEPART`) on the ramp; a diverged run: the integrator's
    diagnosis and the load it had reached."""
    rows = []
    for rec in select(records, hmps_lee_dli):
        res, p = rec["result"], rec["params"]
        row = {"solver": label(rec), "L [m]": p["scene_args"]["length"], "size": res["particles"], "DLI load P L^2/EI": p["load"],
               "DLI outcome": res["outcome"], "wall [s]": rec["wall_time"]}
        static = static_of(records, rec)
        rising = None
        if static is not None:
            df = path_frame(static["result"])
            lim = first_limit(df.to_dict("records"))
            rising = df.iloc[:lim["index"] + 1] if lim is not None else None
        if rising is not None:  # the path's rows start at its first step: the unloaded state (0, 0) before them
            load_s, down_s = np.r_[0.0, rising["P [N]"]], np.r_[0.0, rising["down"]]
            limit = lim["load_factor"] * static["result"]["force"]  # as landmarks(): the parabola's maximum
            row.update({"static limit load [N]": limit, "DLI load / static limit": res["peak"] / limit})
            if res["peak"] < limit:
                row["static down at the DLI load [m]"] = float(np.interp(res["peak"], load_s, down_s))
        if res["outcome"] == "settled":
            row.update({"DLI final down [m]": res["final"]["down"], "DLI final across [m]": res["final"]["across"]})
            if "static down at the DLI load [m]" in row:
                row["DLI down / static down"] = row["DLI final down [m]"] / row["static down at the DLI load [m]"]
            if rising is not None and res["peak"] > limit:
                load, down = np.asarray(res["history"]["load"]), np.asarray(res["history"]["down"])
                ref = np.interp(load, load_s, down_s, right=np.nan)
                off = np.flatnonzero((load < res["peak"]) & ~(np.abs(down - ref) <= DEPART * down_s[-1]))
                row["DLI leaves the static path at [N]"] = float(load[off[0]]) if off.size else np.nan
        else:
            row.update({"DLI stopped at load [N]": res["stopped_at"]["load"], "DLI diagnosis": res["diagnosis"]})
        rows.append(row)
    return pd.DataFrame(rows)


def refinement(table: pd.DataFrame) -> pd.DataFrame:
    """HMPS's limit load of the small frame over the FEM's against the spacing, per E_a, on the row of
    the finest spacing: the order of its error to the FEM between the two finest spacings, and the
    observed order, the Richardson limit and the GCI over the three finest (:func:`continuum.
    convergence.richardson`; from the data alone, so far from the asymptotic range they mean
    nothing, which their GCI says)."""
    hm = table[table["solver"].str.startswith("HMPS") & (table["L [m]"] == SMALL["length"])]
    for _, grp in hm.groupby("E_a / E"):
        grp = grp.sort_values("spacing [mm]")
        if len(grp) < 2:
            continue
        h, f = grp["spacing [mm]"].to_numpy(), grp["limit / FEM hexs2"].to_numpy()
        k = grp.index[0]
        table.loc[k, "order of the error to FEM (two finest)"] = fit_order(h[:2], f[:2] - 1.0).order
        if len(grp) >= 3:
            rich = richardson(h, f)
            table.loc[k, ["observed order", "Richardson limit / FEM hexs2", "GCI (finest)"]] = (
                rich.order, rich.value, rich.gci_fine)
    return table


def plot(records, table):
    fig, axes = plt.subplots(1, 3, figsize=(15, 6.5))
    for rec in select(records, fem_lee) + select(records, hmps_lee):
        df = path_frame(rec["result"])
        th = rec["result"]["theory"]
        L = rec["params"]["scene_args"]["length"]
        style = "-" if "FEM" in label(rec) else "o--"
        for ax, col in zip(axes[:2], ("down", "across")):
            ax.plot(df[col] / L, df["P [N]"] / th["EI_over_L2"], style, ms=3, label=label(rec))
        axes[2].plot(df["arc_length"] / L, df["mu_min"], style, ms=3, label=label(rec))
    for rec in select(records, hmps_lee_dli):
        res, p = rec["result"], rec["params"]
        L, E = p["scene_args"]["length"], res["theory"]["EI_over_L2"]
        name = f"{label(rec)}, to {p['load']:g}"
        if res["outcome"] == "settled":
            h = res["history"]
            line, = axes[0].plot(np.asarray(h["down"]) / L, np.asarray(h["load"]) / E, ":", lw=1,
                                 label=name + " (dynamic)")
            axes[0].plot(res["final"]["down"] / L, p["load"], "*", ms=9, color=line.get_color())
        else:
            axes[0].axhline(p["load"], color="r", lw=0.6, ls=":", label=name + ": diverged")
    for ax in axes[:2]:
        ax.axhline(BEAM_LIMIT, color="k", lw=0.8, ls="--", label="beam models' limit, P L²/EI = 18.5")
        ax.grid(alpha=0.3)
    axes[0].set(xlabel="down / L (load point)", ylabel="P L² / EI")
    axes[1].set(xlabel="across / L (load point)")
    axes[2].axhline(0, color="k", lw=0.8)
    axes[2].set(xlabel="arc length / L", ylabel="mu_min (lowest, over unloaded)", title="stability monitor")
    axes[2].grid(alpha=0.3)
    handles, names = axes[0].get_legend_handles_labels()
    fig.legend(handles, names, loc="lower center", ncol=3, fontsize=7)
    fig.suptitle("Lee's frame: arc-length paths through the first limit point; the dynamic load increment (DLI, "
                 "dotted; settled states: stars)")
    fig.tight_layout(rect=(0, 0.26, 1, 1))
    return fig


def report(records, quick: bool):
    table = refinement(summarize(records))
    dli = dli_summary(records)
    parts = [f"{r['solver']}: limit {r.get('limit load [N]', np.nan) / 1e3:.4g} kN "
             f"(P L²/EI = {r['limit P L^2/EI']:.4g}, {r['limit / FEM hexs2']:.4f} of FEM hexs2)"
             for _, r in table.iterrows()]
    reading = "First limit load: " + "; ".join(parts) + "."
    for _, r in table.dropna(subset=["observed order"]).iterrows() if "observed order" in table else ():
        reading += (f" {r['solver']}: its error to the FEM falls at order "
                    f"{r['order of the error to FEM (two finest)']:.2f} (two finest spacings); over l0 = 10, 5, 3.33 mm "
                    f"the observed order is {r['observed order']:.2f} and the Richardson limit "
                    f"{r['Richardson limit / FEM hexs2']:.4f} of the FEM (GCI {r['GCI (finest)']:.3g}).")
    for _, r in dli.iterrows():
        reading += f" {r['solver']} to {r.get('DLI load / static limit', np.nan):.3f} of its static limit: "
        if r["DLI outcome"] == "settled":
            reading += (f"settles at down = {r['DLI final down [m]']:.4g} m"
                        + (f" ({r['DLI down / static down']:.4f} of the static path's)"
                           if np.isfinite(r.get("DLI down / static down", np.nan)) else
                           f", off the static path (left it at {r['DLI leaves the static path at [N]'] / 1e3:.4g} kN)")
                        + ".")
        else:
            reading += f"diverged at {r['DLI stopped at load [N]'] / 1e3:.4g} kN ({r['DLI diagnosis'][:90]})."
    note = ("Lee's frame, steel, section 20 mm (in plane) x 30 mm, mean-slab hinge pins; 'limit': the parabola through "
            "the load's first local maximum along the arc length; 'snap-back': the maximum of the load point's downward "
            "displacement after the limit; mu_min: the tangent's lowest eigenvalue in the mass metric over the "
            "unloaded one's (the out-of-plane mode's where it is the lowest); negative: the count of negative tangent "
            "eigenvalues; DLI: the dynamic load increment, the load ramped over 5 member periods and held.")
    if len(dli):
        table = pd.concat([table, dli], ignore_index=True)
    return [write_table(table, STUDY, reading, quick, note), save_figure(plot(records, table), STUDY, reading, quick)]


def regression(records) -> dict:
    out = {}
    for _, r in summarize(records).iterrows():
        tol = FEM_RTOL if r["solver"].startswith("FEM") else HMPS_RTOL
        out[f"{r['solver']} limit load"] = rel(r["limit load [N]"], tol)
        out[f"{r['solver']} steps"] = count(r["steps"])
    for _, r in dli_summary(records).iterrows():
        out[f"{r['solver']} to {r['DLI load P L^2/EI']:g} settled"] = absolute(float(r["DLI outcome"] == "settled"), 0)
        if r["DLI outcome"] == "settled":
            out[f"{r['solver']} to {r['DLI load P L^2/EI']:g} final down"] = rel(r["DLI final down [m]"], HMPS_RTOL)
    return out
