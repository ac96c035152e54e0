"""Error against run time: which method buys which accuracy at which cost.

For the cantilever of Table 3 (the same cases, taken from its cache), each method and
spacing as a point: |HMPS / FEM - 1| (the discretization error of HMPS against the
mesh-converged FEM of the same problem) against the wall time of the static solve,
log-log.  The static solvers all reach the same equilibrium, so at a given spacing they
share the error and differ in cost; finer spacing buys accuracy at a price.

    python -m studies.error_vs_time [--quick]
"""
import matplotlib.pyplot as plt
import numpy as np

from . import table3_spacing
from .report import save_figure, write_table


def cases(quick: bool):
    return table3_spacing.cases(quick)


def report(records, quick: bool):
    df = table3_spacing.summarize(records)
    df["error"] = (df["hmps/FEM"] - 1).abs()
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    markers = {0.04: "s", 0.08: "^", 0.16: "o"}
    for (method, L), g in df.groupby(["method", "L_m"]):
        ax.loglog(g.wall_s, g.error, markers[L] + ("-" if method != "dr" else "--"),
                  label=f"{method}, L = {L:g} m")
        for _, r in g.iterrows():
            ax.annotate(f"{r.l0_mm:g} mm", (r.wall_s, r.error), fontsize=7, xytext=(3, 3), textcoords="offset points")
    ax.set(xlabel="wall time of the static solve [s]", ylabel="|HMPS / FEM - 1|",
           title="Cantilever: error against run time")
    ax.legend(fontsize=7)
    g = df[df.L_m == 0.16]
    speed = (g[g.method == "dr"].set_index("l0_mm").wall_s / g[g.method == table3_spacing.FAST].set_index("l0_mm").wall_s).dropna()
    reading = (f"Same error, different cost: at L = 0.16 m adaptive DR reaches the equilibrium "
               f"{speed.min():.0f}-{speed.max():.0f}x sooner than the paper's viscous DR; halving l0 cuts the "
               f"error from {g.error.max():.2f} to {g.error.min():.3f}.")
    cols = ["L_m", "l0_mm", "method", "hmps/FEM", "error", "wall_s", "steps", "particles"]
    return [save_figure(fig, "error_vs_time", reading, quick),
            write_table(df[cols], "error_vs_time", reading, quick, "From the table3_spacing cases.")]


if __name__ == "__main__":
    from .__main__ import main_single
    main_single(__import__(__name__, fromlist=["x"]))
