"""Influence radius sweep: accuracy, neighbours per particle and run time against re/l0.

Claim checked: how the choice of re (which the paper does not state) moves the answer
and the cost.  Cantilever L = 0.08 m (bending, where re matters most) and the axial
bar, re/l0 = 2.1, 2.5, 3.0, 3.5, 4.0, against the FEM solution of the same problem.

    python -m studies run radius_sweep [--quick]
"""
import matplotlib.pyplot as plt
import pandas as pd

from ..adapters.tasks import fem_case, hmps_static
from ..harness.cases import Case
from ..harness.regression import HMPS_RTOL, rel
from ..harness.report import save_figure, write_table

STUDY = "radius_sweep"
RADII = (2.1, 2.5, 3.0, 3.5, 4.0)


def scenes():
    """The swept scenes, quick and full alike (at 2 mm, re = 4 l0 means 116 neighbours and minutes per case)."""
    l0 = 4e-3
    return [("cantilever", {"l0": l0, "length": 0.08}, "tip", 0.01),
            ("axial_bar", {"l0": l0 / 2}, "delta", 5e-3)]


def cases(quick: bool):
    out = []
    for scene, args, _, h in scenes():
        # physical mass: the Gershgorin mass needs the assembled tangent, which covers re < 2.5 l0 only
        out += [Case(STUDY, hmps_static, dict(scene=scene, scene_args=args, method="adr", mass="physical",
                                              re_factor=re)) for re in RADII]
        out.append(fem_case(STUDY, scene, args, h=h))
    return out


def summarize(records) -> pd.DataFrame:
    rows, k = [], 0
    for scene, args, q, _ in scenes():
        group, fem = records[k:k + len(RADII)], records[k + len(RADII)]
        k += len(RADII) + 1
        ref = fem["result"]["readouts"][q]["value"]
        for rec in group:
            r = rec["result"]
            rows.append({"scene": scene, "l0_mm": args["l0"] * 1e3, "re/l0": rec["params"]["re_factor"],
                         "readout": q, "hmps": r["readouts"][q], "fem": ref, "hmps/FEM": r["readouts"][q] / ref,
                         "neighbours": r["pairs_per_particle"], "steps": r["stats"]["steps"],
                         "wall_s": rec["wall_time"]})
    return pd.DataFrame(rows)


def report(records, quick: bool):
    df = summarize(records)
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    for scene, g in df.groupby("scene"):
        axes[0].plot(g["re/l0"], g["hmps/FEM"], "o-", label=scene)
        axes[1].plot(g["re/l0"], g["neighbours"], "o-", label=scene)
        axes[2].plot(g["re/l0"], g["wall_s"], "o-", label=scene)
    axes[0].axhline(1, color="k", lw=0.5)
    for ax, lab in zip(axes, ("HMPS / FEM", "neighbours per particle", "wall time [s]")):
        ax.set(xlabel="re / l0", ylabel=lab)
        ax.legend(fontsize=8)
    c = df[df.scene == "cantilever"]
    reading = (f"Cantilever L = 0.08 m: HMPS/FEM goes from {c['hmps/FEM'].iloc[0]:.3f} at re = 2.1 l0 to "
               f"{c['hmps/FEM'].iloc[-1]:.3f} at 4.0 l0, with {c['neighbours'].iloc[0]:.0f} to "
               f"{c['neighbours'].iloc[-1]:.0f} neighbours per particle: a larger re is softer in bending and dearer.")
    return [write_table(df, STUDY, reading, quick, "Solver: adaptive DR with the physical mass; FEM: Hex2, Richardson over three meshes."),
            save_figure(fig, STUDY, reading, quick)]


def regression(records) -> dict:
    return {f"{r.scene} re={r['re/l0']:g} hmps/FEM": rel(r["hmps/FEM"], HMPS_RTOL)
            for _, r in summarize(records).iterrows()}
