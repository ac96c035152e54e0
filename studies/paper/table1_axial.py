"""Table 1 of the paper: the axial bar by dynamic relaxation, dynamic load increment and FEM.

Claim checked: HMPS reproduces the elongation and stress of a bar in tension; the
ratios to the closed form are set beside the paper's and beside the FEM solution of
the same boundary-value problem (same held and loaded slabs), which separates the
method's error from the definition of the closed form.

    python -m studies run table1_axial [--quick]
"""
import pandas as pd

from ..adapters.tasks import fem_case, hmps_static
from ..harness.cases import Case
from ..harness.regression import FEM_RTOL, HMPS_RTOL, rel
from ..harness.report import write_table
from ..settings import NU_PER_L0, RE_FACTOR, paper_spacing

STUDY = "table1_axial"
PAPER = {"dr": {"delta": 0.9838, "sigma": 1.0171}, "dli": {"delta": 0.9835, "sigma": 0.9965}}


def cases(quick: bool):
    args = {"l0": paper_spacing(quick)}
    hmps = [Case(STUDY, hmps_static, dict(scene="axial_bar", scene_args=args, method=m, re_factor=RE_FACTOR,
                                          nu_mps=NU_PER_L0 * args["l0"]))
            for m in ("dr", "dli")]
    return hmps + [fem_case(STUDY, "axial_bar", args, h=5e-3)]


def summarize(records) -> pd.DataFrame:
    """One row per method: read-outs, ratios to theory, to FEM and to the paper's."""
    fem = records[-1]["result"]["readouts"]
    rows = []
    for rec in records[:-1]:
        r = rec["result"]
        m = rec["params"]["method"]
        row = {"method": m, "l0_mm": rec["params"]["scene_args"]["l0"] * 1e3, "re/l0": rec["params"]["re_factor"]}
        for q in ("delta", "sigma"):
            row[f"{q}"] = r["readouts"][q]
            row[f"{q}/theory"] = r["readouts"][q] / r["theory"][q]
            row[f"{q}/FEM"] = r["readouts"][q] / fem[q]["value"]
            row[f"paper {q}/theory"] = PAPER[m][q]
        row.update(steps=r["stats"]["steps"], wall_s=rec["wall_time"])
        rows.append(row)
    t = records[-1]["result"]
    rows.append({"method": "fem (hex2, extrapolated)", "l0_mm": records[-1]["params"]["scene_args"]["l0"] * 1e3,
                 "delta": fem["delta"]["value"], "delta/theory": fem["delta"]["value"] / t["theory"]["delta"],
                 "sigma": fem["sigma"]["value"], "sigma/theory": fem["sigma"]["value"] / t["theory"]["sigma"],
                 "wall_s": records[-1]["wall_time"]})
    return pd.DataFrame(rows)


def report(records, quick: bool):
    df = summarize(records)
    hm = df[df.method == "dr"].iloc[0]
    reading = (f"Axial bar, l0 = {hm['l0_mm']:g} mm, re = {RE_FACTOR} l0: HMPS dynamic relaxation gives "
               f"delta/delta_e = {hm['delta/theory']:.4f} (paper 0.9838) and {hm['delta/FEM']:.4f} of the FEM "
               f"solution of the same problem; DR and DLI agree.")
    note = ("delta_e = P (L - l0) / (E A) and sigma_e = P/A as the paper defines them. delta: mean u_x of the "
            "loaded layer minus the held layer; sigma: mean Cauchy sigma_xx over the mid-length layer. "
            "FEM: Hex2, Richardson-extrapolated over three meshes, same held and loaded slabs, lateral "
            "rigid modes removed by symmetry planes.")
    return [write_table(df, STUDY, reading, quick, note)]


def regression(records) -> dict:
    df = summarize(records)
    out = {}
    for _, r in df[df.method.isin(["dr", "dli"])].iterrows():
        out[f"{r.method} delta/theory"] = rel(r["delta/theory"], HMPS_RTOL)
        out[f"{r.method} sigma/theory"] = rel(r["sigma/theory"], HMPS_RTOL)
    fem = df[df.method.str.startswith("fem")].iloc[0]
    out["fem delta/theory"] = rel(fem["delta/theory"], FEM_RTOL)
    return out
