"""Compare a user's scene file: HMPS at the file's spacings against the converged FEM reference.

This module owns the ``compare`` command (``python -m studies compare SCENE.toml [--workers N]
[--force]``, ``make compare SCENE=...``): it reads a TOML scene file
(:mod:`studies.scenes.files`), runs HMPS at every spacing of its ``[run]`` table and the
mesh-converged FEM reference (Richardson over ``h / refinements``, its GCI the reference's error
estimate) as cached cases of the harness (study ``user_<name>``: an interrupted run resumes, a
finished one is read back), and writes under ``<reports>/user/<name>/``:

* ``compare.csv`` / ``compare.md``: per read-out and spacing, l0 [mm], particles, HMPS, FEM,
  FEM GCI, HMPS/FEM, the observed order (one per read-out: the slope of |HMPS - FEM| against
  l0 between the two finest spacings, the FEM value taken as exact) and the HMPS wall time [s];
* ``error_vs_time.png``: |HMPS/FEM - 1| against the HMPS wall time, one line per read-out, with
  the FEM reference's GCI and its wall time for comparison.

The cases carry the file's parsed content (strict JSON, :func:`studies.scenes.files.json_content`),
never its path, so a worker rebuilds the scene from the parameters alone (scene ``"file"`` of
:data:`studies.scenes.SCENES`).
"""
import argparse
import math
import sys

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from continuum.errors import InputError

from ..adapters.tasks import fem_case, hmps_static
from ..harness.cases import Case
from ..harness.executor import run_cases
from ..harness.paths import reports
from ..harness.report import once_per_group, save_figure, write_table
from ..scenes.files import json_content, load_scene, read_content

PROG = "python -m studies compare"


def study_name(scene_name: str) -> str:
    """The cache folder of a scene file's cases."""
    return f"user_{scene_name}"


def out_folder(scene_name: str):
    """``<reports>/user/<name>``: where the comparison of a scene file is written."""
    return reports() / "user" / scene_name


def cases(content: dict, scene, spec) -> list:
    """The HMPS case of every spacing (coarsest first), then the FEM reference case."""
    study = study_name(scene.name)
    data = json_content(content)
    out = [Case(study, hmps_static, dict(scene="file", scene_args={"content": data, "l0": l0}, method=spec.solver,
                                         re_factor=spec.re_factor, tol_res=spec.tol_res))
           for l0 in spec.spacings]
    # one continuum problem: the FEM of any spacing's scene is the same; take the coarsest
    out.append(fem_case(study, "file", {"content": data, "l0": spec.spacings[0]}, h=spec.fem_h,
                        refinements=spec.refinements, element=spec.element))
    return out


def observed_order(l0, hmps, fem: float) -> float:
    """Slope of log |HMPS - FEM| against log l0 between the two finest spacings (NaN if fewer
    than two spacings or an error is zero)."""
    if len(l0) < 2:
        return math.nan
    e1, e2 = abs(hmps[-2] - fem), abs(hmps[-1] - fem)
    if e1 == 0 or e2 == 0:
        return math.nan
    return math.log(e1 / e2) / math.log(l0[-2] / l0[-1])


def summarize(scene, spec, records) -> tuple:
    """(per read-out and spacing table, FEM reference record) of the comparison's records."""
    hmps, fem = records[:-1], records[-1]
    ref = fem["result"]["readouts"]
    rows = []
    for q in scene.readouts:
        vals = [r["result"]["readouts"][q] for r in hmps]
        order = observed_order(spec.spacings, vals, ref[q]["value"])
        for k, (l0, rec, v) in enumerate(zip(spec.spacings, hmps, vals)):
            f = ref[q]["value"]
            rows.append({"read-out": q, "l0 [mm]": l0 * 1e3, "particles": rec["result"]["particles"], "HMPS": v,
                         "FEM": f, "FEM GCI": ref[q]["gci"], "HMPS/FEM": v / f if f else math.nan,
                         "observed order": order, "wall time [s]": rec["wall_time"]})
    return once_per_group(pd.DataFrame(rows), "observed order", "read-out", keep="last"), fem


def plot(scene, rows: pd.DataFrame, fem: dict):
    fig, ax = plt.subplots(figsize=(7, 5))
    for (q, g), m in zip(rows.groupby("read-out", sort=False), "osD^v<>"):
        err = (g["HMPS/FEM"] - 1).abs()
        line, = ax.loglog(g["wall time [s]"], err, m + "-", label=f"HMPS {q}")
        for t, e, l0 in zip(g["wall time [s]"], err, g["l0 [mm]"]):
            ax.annotate(f"{l0:g} mm", (t, e), textcoords="offset points", xytext=(4, 4), fontsize=7,
                        color=line.get_color())
        gci = float(g["FEM GCI"].iloc[0])
        if gci > 0 and math.isfinite(gci):
            ax.axhline(gci, color=line.get_color(), lw=0.8, ls="--", label=f"FEM GCI {q}")
    t_fem = float(np.sum(fem["result"]["stats"]["wall_time"]))
    ax.axvline(t_fem, color="0.5", lw=0.8, ls=":", label=f"FEM reference ({t_fem:.1f} s, all meshes)")
    ax.set(xlabel="HMPS wall time [s]", ylabel="|HMPS / FEM - 1| [-]",
           title=f"{scene.name}: HMPS error against run time")
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    return fig


def report(scene, spec, records) -> list:
    rows, fem = summarize(scene, spec, records)
    folder = out_folder(scene.name)
    finest = rows.groupby("read-out", sort=False).last()
    reading = (f"{scene.name}: HMPS/FEM at l0 = {spec.spacings[-1] * 1e3:g} mm: "
               + "; ".join(f"{q} {r['HMPS/FEM']:.4f}" for q, r in finest.iterrows()) + ".")
    stats = fem["result"]["stats"]
    note = (f"FEM reference: {stats['element']}, {'SVK' if scene.nonlinear else 'linear'}, Richardson over "
            f"h = {', '.join(f'{h * 1e3:g}' for h in stats['h'])} mm ({', '.join(map(str, stats['n_dof']))} dofs, "
            f"{np.sum(stats['wall_time']):.1f} s); its GCI is its error estimate. HMPS: {spec.solver}, "
            f"residual {spec.tol_res:g}, re = {spec.re_factor:g} l0. Observed order: slope of |HMPS - FEM| "
            "against l0 between the two finest spacings. Wall time: the HMPS case (model build and solve).")
    if scene.claim:
        note = f"Claim: {scene.claim}. " + note
    return [write_table(rows, "compare", reading, False, note, folder=folder),
            save_figure(plot(scene, rows, fem), "error_vs_time", reading, False, folder=folder)]


def main(argv=None) -> int:
    from ..harness.cli import fail, workers_arg

    p = argparse.ArgumentParser(prog=PROG, description=__doc__.strip().splitlines()[0])
    p.add_argument("scene", metavar="SCENE.toml", help="the scene file (see studies/scenes/files.py, examples/)")
    p.add_argument("--workers", type=workers_arg, default="auto",
                   help="local worker processes: N or 'auto' (default: one per core; 1: in this process)")
    p.add_argument("--force", action="store_true", help="recompute cases even if cached")
    args = p.parse_args(argv)
    try:
        content, _ = read_content(args.scene)
        scene, spec = load_scene(args.scene)
    except InputError as e:
        fail(str(e))
    todo = cases(content, scene, spec)
    print(f"{scene.name}: HMPS at l0 = {', '.join(f'{l0 * 1e3:g}' for l0 in spec.spacings)} mm and the FEM "
          f"reference ({len(todo)} cases)", file=sys.stderr)
    records = run_cases(todo, args.workers, desc=study_name(scene.name), force=args.force)
    for out in report(scene, spec, records):
        print(f"{out.path}: {out.reading}")
    return 0
