"""Error against run time: which method buys which accuracy at which cost.

For the cantilever of Table 3 (the same cases, taken from its cache), each method and
spacing as a point: |HMPS / FEM - 1| (the discretization error of HMPS against the
mesh-converged FEM of the same problem) against the wall time of the static solve,
log-log.  The static solvers all reach the same equilibrium, so at a given spacing they
share the error and differ in cost; finer spacing buys accuracy at a price.

    python -m studies run error_vs_time [--quick]
"""
import matplotlib.pyplot as plt

from ..adapters.tasks import hmps_static
from ..harness.cases import Case
from ..harness.report import save_figure, write_table
from ..paper import table3_spacing
from ..settings import RE_FACTOR

STUDY = "error_vs_time"


def cases(quick: bool):
    """Table 3's cases (dr, nk, FEM) plus adaptive DR and kinetic damping where they are cheap
    (l0 >= 2 mm), as separate methods."""
    extra = [Case(STUDY, hmps_static, dict(scene="cantilever", scene_args={"l0": l0, "length": L}, method=m,
                                           re_factor=RE_FACTOR))
             for L in table3_spacing.LENGTHS for l0 in table3_spacing.spacings(quick) if l0 >= 2e-3
             for m in ("adr", "kd")]
    return table3_spacing.cases(quick) + extra


def report(records, quick: bool):
    df = table3_spacing.summarize(records)
    df["error"] = (df["hmps/FEM"] - 1).abs()
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    markers = {0.04: "s", 0.08: "^", 0.16: "o"}
    colours = {"dr": "k", "adr": "C0", "nk": "C1", "kd": "C2"}
    for (method, L), g in df.groupby(["method", "L_m"]):
        ax.loglog(g.wall_s, g.error, markers[L] + ("-" if method != "dr" else "--"), color=colours.get(method),
                  label=f"{method}, L = {L:g} m")
        for _, r in g.iterrows():
            ax.annotate(f"{r.l0_mm:g} mm", (r.wall_s, r.error), fontsize=7, xytext=(3, 3), textcoords="offset points")
    ax.set(xlabel="wall time of the static solve [s]", ylabel="|HMPS / FEM - 1|",
           title="Cantilever: error against run time")
    ax.legend(fontsize=7)
    g = df[df.L_m == 0.16]
    t = g.pivot_table(index="l0_mm", columns="method", values="wall_s")
    coarse = t.index.max()
    fastest = t.loc[coarse].drop("dr").idxmin()
    reading = (f"Same error, different cost: at L = 0.16 m and l0 = {coarse:g} mm the fastest solver ({fastest}) "
               f"reaches the paper's equilibrium {t.loc[coarse, 'dr'] / t.loc[coarse, fastest]:.0f}x sooner than "
               f"viscous DR; refining l0 from {g.l0_mm.max():g} to {g.l0_mm.min():g} mm cuts the error from "
               f"{g.error.max():.2f} to {g.error.min():.3f} at {t.loc[t.index.min()].min():.0f} s.")
    cols = ["L_m", "l0_mm", "method", "hmps/FEM", "error", "wall_s", "steps", "particles"]
    return [save_figure(fig, "error_vs_time", reading, quick),
            write_table(df[cols], "error_vs_time", reading, quick, "From the table3_spacing cases (dr, nk with tol_res 1e-4), plus adr and kd.")]
