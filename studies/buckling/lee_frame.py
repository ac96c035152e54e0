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
section: L/d = 7.5) through the limit point only, FEM HexS2 h = 10 mm and HMPS l0 = 5 mm (E_a = 0).
Full: the small frame, a short one (L = 0.3 m, L/d = 15) and the frame itself (L = 1.2 m) by FEM
(HexS2 h = 10 mm, 2 x 3 elements over the section, and Hex2 on the same mesh as the element
check), HMPS l0 = 5 mm at E_a = 0 and E on the small frame and at E_a = 0 on the short one (the frame
itself, 11.6k particles, would cost ~1 min an arc-length step here: not run), each through the
snap-back.  The HMPS dynamic load increment
(:func:`studies.adapters.tasks_lee.hmps_lee_dli`, the load ramped over 5 member periods, then
held) is not in the set: on the small frame at l0 = 5 mm, loaded to 1.2 and to 0.7 times the beam
limit load (1.99 and 1.16 times HMPS's own limit), it inverts a particle of the load slab during
the dynamic snap (DivergenceError at steps 4624 and 7208, the ramp ending at ~5800; measured).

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
from continuum.monitor import MU_TOL

from ..adapters.path_trace import first_limit
from ..adapters.tasks_lee import fem_lee, hmps_lee, hmps_lee_dli
from ..harness.cases import Case
from ..harness.records import select
from ..harness.regression import FEM_RTOL, HMPS_RTOL, count, rel
from ..harness.report import save_figure, write_table
from ..settings import KONDO_EA, RE_FACTOR

STUDY = "lee_frame"
SMALL = {"length": 0.15, "load_at": 0.03}
SHORT = {"length": 0.3, "load_at": 0.06}
FULL = {"length": 1.2, "load_at": 0.24}
BEAM_LIMIT = 18.5  # P L^2 / EI at the first limit point of beam models (orientation only)
DLI_RATIO = 1.2
DEPART = 0.05  # relative distance from the static path at which the dynamic one has left it


def setting(quick: bool) -> dict:
    """Frames of the FEM, the FEM (element, h), HMPS (frame, l0, E_a / E), the stop criterion."""
    if quick:
        return {"frames": (SMALL,), "fem": (("hexs2", 0.01),), "hmps": ((SMALL, 5e-3, 0.0), (SMALL, 5e-3, KONDO_EA)),
                "until": "limit", "dli": False}
    return {"frames": (SMALL, SHORT, FULL), "fem": (("hexs2", 0.01), ("hex2", 0.01)),
            "hmps": ((SMALL, 5e-3, 0.0), (SMALL, 5e-3, KONDO_EA), (SHORT, 5e-3, 0.0)), "until": "snap-back",
            "dli": False}  # DLI: see the module docstring (it inverts a particle)


def cases(quick: bool):
    st = setting(quick)
    out = [Case(STUDY, fem_lee, dict(scene_args=args, h=h, element=element, ds=0.02 * args["length"], until=st["until"]))
           for args in st["frames"] for element, h in st["fem"]]
    out += [Case(STUDY, hmps_lee, dict(scene_args=args, l0=l0, ea=ea, re_factor=RE_FACTOR, ds=0.02 * args["length"],
                                       until=st["until"])) for args, l0, ea in st["hmps"]]
    if st["dli"]:
        out.append(Case(STUDY, hmps_lee_dli, dict(scene_args=SMALL, l0=5e-3, load_ratio=DLI_RATIO, re_factor=RE_FACTOR)))
    return out


def cost(case) -> float:
    """Seconds, measured on the shared 2-core machine: an arc-length step of FEM ~4 s on the frame
    itself (29.9k dofs), 2.5 s on the short frame; HMPS ~5 s on the small frame (1536 particles),
    estimated 4 x that on the short one."""
    L = case.params["scene_args"]["length"]
    per_step = 4.0 * L / 1.2 + 2.0 if case.task is fem_lee else 5.0 * (L / 0.15) ** 2
    return 600.0 if case.task is hmps_lee_dli else per_step * (70 if case.params.get("until") == "snap-back" else 20)


def label(rec) -> str:
    p = rec["params"]
    L = p["scene_args"]["length"]
    if "h" in p:
        return f"FEM {p['element']} h = {p['h'] * 1e3:g} mm, L = {L:g} m"
    return f"HMPS l0 = {p['l0'] * 1e3:g} mm, E_a = {p['ea']:g} E, L = {L:g} m"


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
        row = {"solver": label(rec), "L [m]": rec["params"]["scene_args"]["length"],
               "size": res.get("n_dof", res.get("particles")), **landmarks(df), "steps": len(df),
               "wall [s]": rec["wall_time"]}
        row["limit P L^2/EI"] = row.get("limit load [N]", np.nan) / EI_L2
        rows.append(row)
    table = pd.DataFrame(rows)
    if not len(table):
        return table
    for L in table["L [m]"].unique():
        here = table["L [m]"] == L
        fem = table[here & table["solver"].str.startswith("FEM hexs2")]
        ref = float(fem["limit load [N]"].iloc[0]) if len(fem) and "limit load [N]" in fem else np.nan
        table.loc[here, "limit / FEM hexs2"] = table.loc[here, "limit load [N]"] / ref
    return table


def dli_summary(records) -> dict:
    """Where the dynamic load increment leaves HMPS's static path of the same frame and spacing (its
    ``down`` more than :data:`DEPART` off the static one at the same load, on the ramp) and where
    it lands."""
    recs = select(records, hmps_lee_dli)
    if not recs:
        return {}
    res, p = recs[0]["result"], recs[0]["params"]
    h = res["history"]
    load, down = np.asarray(h["load"]), np.asarray(h["down"])
    out = {"DLI peak load [N]": res["peak"], "DLI final down [m]": res["final"]["down"],
           "DLI final across [m]": res["final"]["across"], "DLI wall [s]": recs[0]["wall_time"]}
    static = [r for r in select(records, hmps_lee, length=p["scene_args"]["length"], l0=p["l0"]) if r["params"]["ea"] == 0]
    if static:
        df = path_frame(static[0]["result"])
        rising = df.iloc[:int(np.argmax(df["P [N]"])) + 1]
        ref = np.interp(load, rising["P [N]"], rising["down"], right=np.nan)
        off = np.flatnonzero((load < res["peak"]) & ~(np.abs(down - ref) <= DEPART * np.abs(ref)))
        out["DLI departs from the static path at [N]"] = float(load[off[0]]) if off.size else np.nan
        out["static limit load [N]"] = float(rising["P [N]"].max())
    return out


def plot(records, table):
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    for rec in select(records, fem_lee) + select(records, hmps_lee):
        df = path_frame(rec["result"])
        th = rec["result"]["theory"]
        L = rec["params"]["scene_args"]["length"]
        style = "-" if "FEM" in label(rec) else "o--"
        for ax, col in zip(axes[:2], ("down", "across")):
            ax.plot(df[col] / L, df["P [N]"] / th["EI_over_L2"], style, ms=3, label=label(rec))
        axes[2].plot(df["arc_length"] / L, df["mu_min"], style, ms=3, label=label(rec))
    for rec in select(records, hmps_lee_dli):
        h, th = rec["result"]["history"], rec["result"]["theory"]
        L = rec["params"]["scene_args"]["length"]
        axes[0].plot(np.asarray(h["down"]) / L, np.asarray(h["load"]) / th["EI_over_L2"], ":", lw=1,
                     label=f"HMPS DLI l0 = {rec['params']['l0'] * 1e3:g} mm, L = {L:g} m (dynamic)")
    for ax in axes[:2]:
        ax.axhline(BEAM_LIMIT, color="k", lw=0.8, ls="--", label="beam models' limit, P L²/EI = 18.5")
        ax.grid(alpha=0.3)
    axes[0].set(xlabel="down / L (load point)", ylabel="P L² / EI")
    axes[1].set(xlabel="across / L (load point)")
    axes[2].axhline(0, color="k", lw=0.8)
    axes[2].set(xlabel="arc length / L", ylabel="mu_min (lowest, over unloaded)", title="stability monitor")
    axes[2].grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle("Lee's frame: arc-length paths through the first limit point")
    fig.tight_layout()
    return fig


def report(records, quick: bool):
    table = summarize(records)
    dli = dli_summary(records)
    parts = [f"{r['solver']}: limit {r.get('limit load [N]', np.nan) / 1e3:.4g} kN "
             f"(P L²/EI = {r['limit P L^2/EI']:.4g}, {r['limit / FEM hexs2']:.4f} of FEM hexs2)"
             for _, r in table.iterrows()]
    reading = "First limit load: " + "; ".join(parts) + "."
    if dli:
        reading += (f" DLI to {dli['DLI peak load [N]'] / 1e3:.4g} kN: leaves the static path at "
                    f"{dli.get('DLI departs from the static path at [N]', np.nan) / 1e3:.4g} kN and lands at down = "
                    f"{dli['DLI final down [m]']:.4g} m.")
    note = ("Lee's frame, steel, section 20 mm (in plane) x 30 mm, mean-slab hinge pins; 'limit': the parabola through "
            "the load's first local maximum along the arc length; 'snap-back': the maximum of the load point's downward "
            "displacement after the limit; mu_min: the tangent's lowest eigenvalue in the mass metric over the "
            "unloaded one's (the out-of-plane mode's where it is the lowest); negative: the count of negative tangent "
            "eigenvalues.")
    if dli:
        table = pd.concat([table, pd.DataFrame([{"solver": "HMPS DLI l0 = 5 mm, L = 0.15 m", **dli}])], ignore_index=True)
    return [write_table(table, STUDY, reading, quick, note), save_figure(plot(records, table), STUDY, reading, quick)]


def regression(records) -> dict:
    out = {}
    for _, r in summarize(records).iterrows():
        tol = FEM_RTOL if r["solver"].startswith("FEM") else HMPS_RTOL
        out[f"{r['solver']} limit load"] = rel(r["limit load [N]"], tol)
        out[f"{r['solver']} steps"] = count(r["steps"])
    return out
