"""Table 2 of the paper: the shear block, loaded end guided and free, DR, DLI and FEM.

Claim checked: HMPS reproduces the slip and shear stress of a block loaded in shear on
its end.  The paper does not say how the loaded end is held; the table gives both
choices, each against the FEM solution of the same problem, so the reader sees which
one the paper's near-1 ratio implies.

    python -m studies run table2_shear [--quick]
"""
import pandas as pd

from ..adapters.tasks import fem_case, hmps_static
from ..harness.cases import Case
from ..harness.records import find, select
from ..harness.regression import FEM_RTOL, HMPS_RTOL, rel
from ..harness.report import write_table
from ..settings import NU_PER_L0, RE_FACTOR, paper_spacing

STUDY = "table2_shear"
PAPER = {"dr": {"delta": 1.0092, "tau": 0.9993}, "dli": {"delta": 1.0088, "tau": 0.9990}}


def methods(guided: bool, quick: bool):
    """The paper's DR and DLI for the guided end (the paper's case, see the FEM column); for
    the free end at full size, where viscous DR needs ~3e5 steps at 1 mm, adaptive DR."""
    return ("dr", "dli") if guided or quick else ("adr",)


def cases(quick: bool):
    out = []
    for guided in (True, False):
        args = {"l0": paper_spacing(quick), "guided": guided}
        out += [Case(STUDY, hmps_static, dict(scene="shear_block", scene_args=args, method=m,
                                              re_factor=RE_FACTOR, nu_mps=NU_PER_L0 * args["l0"]))
                if m in ("dr", "dli") else
                Case(STUDY, hmps_static, dict(scene="shear_block", scene_args=args, method=m, re_factor=RE_FACTOR))
                for m in methods(guided, quick)]
        out.append(fem_case(STUDY, "shear_block", args, h=5e-3))
    return out


def summarize(records) -> pd.DataFrame:
    rows = []
    for guided in (True, False):
        fem_rec = find(records, "fem_reference", guided=guided)
        fem = fem_rec["result"]["readouts"]
        end = "guided" if guided else "free"
        for rec in select(records, "hmps_static", guided=guided):
            r, m = rec["result"], rec["params"]["method"]
            row = {"loaded end": end, "method": m, "l0_mm": rec["params"]["scene_args"]["l0"] * 1e3}
            for q in ("delta", "tau"):
                row[q] = r["readouts"][q]
                row[f"{q}/theory"] = r["readouts"][q] / r["theory"][q]
                row[f"{q}/FEM"] = r["readouts"][q] / fem[q]["value"]
                row[f"paper {q}/theory"] = PAPER.get(m, {}).get(q, float("nan"))
            row.update(steps=r["stats"]["steps"], wall_s=rec["wall_time"])
            rows.append(row)
        th = fem_rec["result"]["theory"]
        rows.append({"loaded end": end, "method": "fem (hex2, extrapolated)",
                     "l0_mm": fem_rec["params"]["scene_args"]["l0"] * 1e3,
                     "delta": fem["delta"]["value"], "delta/theory": fem["delta"]["value"] / th["delta"],
                     "tau": fem["tau"]["value"], "tau/theory": fem["tau"]["value"] / th["tau"],
                     "wall_s": fem_rec["wall_time"]})
    return pd.DataFrame(rows)


def report(records, quick: bool):
    df = summarize(records)
    g = df[(df["loaded end"] == "guided") & (df.method == "dr")].iloc[0]
    f = df[(df["loaded end"] == "free") & (df.method == "fem (hex2, extrapolated)")].iloc[0]
    gf = df[(df["loaded end"] == "guided") & (df.method == "fem (hex2, extrapolated)")].iloc[0]
    closer = "guided" if abs(gf["delta/theory"] - PAPER["dr"]["delta"]) < abs(f["delta/theory"] - PAPER["dr"]["delta"]) else "free"
    reading = (f"Shear block, l0 = {g['l0_mm']:g} mm: FEM of the same problem gives delta/delta_e = "
               f"{gf['delta/theory']:.4f} with the loaded end guided and {f['delta/theory']:.3f} with it free; the "
               f"paper's 1.0092 is closer to the {closer} end. HMPS DR, guided: {g['delta/theory']:.4f} of delta_e, "
               f"{g['delta/FEM']:.4f} of FEM.")
    note = ("delta_e = P L/(G A) with L = 0.02 m, A = 4e-4 m^2 (the paper's definition); four clamped layers; "
            "guided = last layer held in x and z. delta: mean u_y of the loaded layer; tau: mean Cauchy sigma_xy "
            "over the mid-span layer. FEM: Hex2, Richardson-extrapolated over three meshes, same slabs.")
    return [write_table(df, STUDY, reading, quick, note)]


def regression(records) -> dict:
    out = {}
    for _, r in summarize(records).iterrows():
        key = f"{r['loaded end']} {r.method.split()[0]}"
        out[f"{key} delta/theory"] = rel(r["delta/theory"], FEM_RTOL if key.endswith("fem") else HMPS_RTOL)
    return out
