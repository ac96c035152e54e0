"""Fig. 5 of the paper: geometric nonlinearity, HMPS against SVK FEM and the elastica.

Claims checked: (1) HMPS (St. Venant–Kirchhoff, total Lagrangian) follows the nonlinear
load–deflection path of the same scene solved by SVK FEM (Newton, mesh-converged), with
the same membrane stiffening of the axially held beams; (2) the cantilever at large
rotation (alpha = P L^2/EI = 2, 45 deg at the tip) follows the elastica; (3) the dynamic
load increment and Newton–Krylov with load steps reach the same equilibrium.
Scenes (studies.scenes): the fixed-fixed beam under 210 kN and the pin-pin (axially held)
and pin-roller (axially free) beams under 420 kN (the paper's loads; section 0.02 x 0.02 m,
span 0.16 m, supports defined in ``midspan_beam``), and ``elastica_cantilever``.
Writes ``fig5_large_deformation`` (table of full-load deflections at every l0 with
HMPS/FEM, and the deformed shapes coloured by von Mises, HMPS beside FEM) and
``load_deflection_<scene>`` (HMPS Newton–Krylov at every l0, the dynamic load increment's
path, SVK FEM, linear FEM, and the elastica for the cantilever).

    python -m studies run fig5_large_deformation [--quick]
"""
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from continuum.closed_form import elastica_cantilever
from hmps.setup.lattice import box_lattice

from ..adapters.tasks import fem_fields, fem_load_path, hmps_static, in_mid_plane
from ..harness import records as rec_
from ..harness.cases import Case
from ..harness.paths import output_name
from ..harness.regression import FEM_RTOL, HMPS_RTOL, rel
from ..harness.report import save_figure, write_table
from ..scenes import SCENES
from ..settings import RE_FACTOR

STUDY = "fig5_large_deformation"
CASES = {"fixed-fixed": ("midspan_beam", {"supports": "fixed-fixed", "force": 210e3}),
         "pin-pin": ("midspan_beam", {"supports": "pin-pin", "force": 420e3}),
         "pin-roller": ("midspan_beam", {"supports": "pin-roller", "force": 420e3}),
         "elastica": ("elastica_cantilever", {"alpha": 2.0})}
LOAD_LEVELS = 10  # load factors 0.1, 0.2, ..., 1 on every curve
FEM_H = 0.01  # FEM meshes h = 10 mm / refinements (2, 4, 6 quadratic elements through the depth)
FEM_ELEMENT = "hexs2"  # 20-node: 0.07 % GCI on the cantilever (fem_reference), half Hex2's cost
DLI_RAMP_TRANSITS = 200.0  # ramp over ~5 periods of the softest beam's first mode: quasi-static
DLI_NU_PER_L0 = 500.0  # nu_mps = 500 m/s x l0: the fastest DR of Fig. 3 at 4 mm


def setting(quick: bool):
    """Spacings of the table, the spacing of the curves and fields, FEM refinements."""
    if quick:
        return dict(l0s=(4e-3,), curve_l0=4e-3, refinements=(1, 2))
    return dict(l0s=(4e-3, 2e-3, 1e-3), curve_l0=2e-3, refinements=(1, 2, 3))


def nk_options(l0: float, curve: bool) -> dict:
    """Load-stepped Newton–Krylov: 10 load levels where a curve is drawn; at 1 mm (67k
    particles, ~10x the cost per Newton step of 2 mm) two steps to a residual of 1e-4 (the
    tip changes < 2e-8 below 1e-2, static solver benchmark)."""
    return dict(load_steps=LOAD_LEVELS, tol_res=1e-6) if curve or l0 > 1.5e-3 else dict(load_steps=2, tol_res=1e-4)


def mid_slice_points(scene: str, args: dict) -> list:
    """Reference positions of the particles within l0/2 of the mid-plane y (as tasks.mid_slice)."""
    sc = SCENES[scene](**args)
    X = box_lattice(sc.size, sc.l0).X
    return X[in_mid_plane(X, sc)].tolist()


def dli_ramp(scene: str, args: dict) -> float:
    sc = SCENES[scene](**args)
    return DLI_RAMP_TRANSITS * sc.size[0] / sc.material.p_wave_speed


def cases(quick: bool):
    """Per spacing (coarse first, so the dear 1 mm cases come last): HMPS Newton–Krylov and
    the SVK FEM of the same scene; then the dynamic load increment at 4 mm and the FEM
    fields at the spacing of the curves."""
    st = setting(quick)
    out = []
    for l0 in st["l0s"]:
        curve = l0 in (st["curve_l0"], 4e-3)
        for key, (scene, extra) in CASES.items():
            args = dict(extra, l0=l0)
            fields = dict(fields_vtu=output_name(quick, "vtu", f"fig5_{key}.vtu")) if l0 == st["curve_l0"] else {}
            out.append(Case(STUDY, hmps_static, dict(scene=scene, scene_args=args, method="nk", re_factor=RE_FACTOR,
                                                     **nk_options(l0, curve), **fields)))
            out.append(Case(STUDY, fem_load_path, dict(scene=scene, scene_args=args, h=FEM_H,
                                                       refinements=list(st["refinements"]),
                                                       n_steps=LOAD_LEVELS if l0 == st["curve_l0"] else 4,
                                                       element=FEM_ELEMENT)))
    for key, (scene, extra) in CASES.items():
        args = dict(extra, l0=4e-3)
        out.append(Case(STUDY, hmps_static, dict(scene=scene, scene_args=args, method="dli", re_factor=RE_FACTOR,
                                                 nu_mps=DLI_NU_PER_L0 * 4e-3, ramp_time=dli_ramp(scene, args),
                                                 history_points=300)))
        args = dict(extra, l0=st["curve_l0"])
        out.append(Case(STUDY, fem_fields, dict(scene=scene, scene_args=args, h=FEM_H / 2, element=FEM_ELEMENT,
                                                n_steps=LOAD_LEVELS, points=mid_slice_points(scene, args))))
    # the dearest last: 1 mm (67k particles)
    return sorted(out, key=lambda c: c.params["scene_args"]["l0"] < 1.5e-3)


def _find(records, task, key, **params):
    """The record of ``task`` for the scene ``key`` of :data:`CASES` with ``params`` (None if none)."""
    scene, extra = CASES[key]
    found = rec_.select(records, task, scene=scene, **extra, **params)
    return found[0] if found else None


def summarize(records) -> pd.DataFrame:
    rows = []
    for key, (scene, _) in CASES.items():
        monitor = SCENES[scene]().monitor
        for rec in records:
            p = rec["params"]
            if rec["task"] != "hmps_static" or p["method"] != "nk" or _find([rec], "hmps_static", key) is None:
                continue
            l0 = p["scene_args"]["l0"]
            fem = _find(records, "fem_load_path", key, l0=l0)["result"]
            ref = fem["readouts"][monitor]
            r = rec["result"]
            sc = SCENES[scene](**p["scene_args"])
            rows.append({"scene": key, "load_N": float(np.abs(sc.loads[0].force).sum()), "l0_mm": l0 * 1e3,
                         "re_l0": p["re_factor"], "particles": r["particles"],
                         "hmps_m": r["readouts"][monitor], "fem_svk_m": ref["value"], "fem_gci": ref["gci"],
                         "fem_linear_m": fem["linear"][monitor], "hmps_over_fem": r["readouts"][monitor] / ref["value"],
                         "svk_over_linear": ref["value"] / fem["linear"][monitor],
                         "theory_m": r["theory"][monitor], "hmps_load_steps": p["load_steps"],
                         "hmps_newton": r["stats"]["iterations"],
                         "hmps_krylov": r["stats"]["steps"], "hmps_wall_s": rec["wall_time"],
                         "fem_dofs_finest": fem["stats"]["n_dof"][-1], "fem_wall_s": sum(fem["stats"]["wall_time"])})
    return pd.DataFrame(rows).sort_values(["scene", "l0_mm"], ascending=[True, False])


def dli_path(rec, scene: str):
    """(load factor, monitored read-out) along the ramp of a dynamic-load-increment record."""
    h = rec["result"]["history"]
    sc = SCENES[scene]()
    lam = np.minimum(np.array(h["t"]) / rec["params"]["ramp_time"], 1.0)
    return lam, sc.readouts[sc.monitor].scale * np.array(h["value"])


def dli_summary(records) -> pd.DataFrame:
    """The dynamic load increment at 4 mm against Newton–Krylov on the same model."""
    rows = []
    for key, (scene, _) in CASES.items():
        monitor = SCENES[scene]().monitor
        dli = _find(records, "hmps_static", key, method="dli")
        nk = _find(records, "hmps_static", key, method="nk", l0=4e-3)
        lam, path = dli_path(dli, scene)
        nk_curve = nk["result"]["curve"]
        on_path = np.interp(lam, [0.0] + nk_curve["load_factor"], [0.0] + nk_curve["value"])
        rows.append({"scene": key, "dli_m": dli["result"]["readouts"][monitor], "nk_m": nk["result"]["readouts"][monitor],
                     "dli_over_nk": dli["result"]["readouts"][monitor] / nk["result"]["readouts"][monitor],
                     "max_path_deviation": float(np.max(np.abs(path - on_path))
                                                 / abs(nk["result"]["readouts"][monitor])),
                     "dli_steps": dli["result"]["stats"]["steps"], "dli_wall_s": dli["wall_time"],
                     "nk_wall_s": nk["wall_time"]})
    return pd.DataFrame(rows)


def plot_curves(records, key, quick):
    scene, extra = CASES[key]
    sc = SCENES[scene](**dict(extra, l0=4e-3))
    monitor = sc.monitor
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for rec in records:
        if _find([rec], "hmps_static", key, method="nk") is not None and "curve" in rec["result"] \
                and len(rec["result"]["curve"]["value"]) > 2:
            c = rec["result"]["curve"]
            ax.plot([0] + c["value"], [0] + c["load_factor"], "o-", ms=4,
                    label=f"HMPS Newton–Krylov, l0 = {rec['params']['scene_args']['l0'] * 1e3:g} mm")
    lam, path = dli_path(_find(records, "hmps_static", key, method="dli"), scene)
    ax.plot(path, lam, "-", lw=1, color="0.5",
            label="HMPS dynamic load increment path, 4 mm")
    l0c = setting(quick)["curve_l0"]
    fem = _find(records, "fem_load_path", key, l0=l0c)["result"]
    c = fem["curves"][-1]
    ax.plot([0] + c["value"], [0] + c["load_factor"], "ks-", ms=4,
            label=f"SVK FEM (h = {fem['stats']['h'][-1] * 1e3:.3g} mm; scene of l0 = {l0c * 1e3:g} mm)")
    ax.plot([0, fem["linear"][monitor]], [0, 1], "k--", label="linear FEM")
    if key == "elastica":
        alphas = np.linspace(0.1, 1.0, LOAD_LEVELS) * extra["alpha"]
        length = sc.theory["tip"] / elastica_cantilever(extra["alpha"])[0]
        ax.plot([0] + [elastica_cantilever(a)[0] * length for a in alphas], np.linspace(0, 1, LOAD_LEVELS + 1), "r:",
                lw=2, label="elastica (Mattiasson)")
    full = float(np.abs(sc.loads[0].force).sum())
    ax.set(xlabel=f"{'tip' if key == 'elastica' else 'mid-span'} deflection [m]", ylabel="load factor P / P_full",
           title=f"{key}: P_full = {full / 1e3:.4g} kN, re = {RE_FACTOR:g} l0")
    ax.legend(fontsize=7)
    return fig


def plot_fields(records, quick):
    fig, axes = plt.subplots(len(CASES), 2, figsize=(12, 2.6 * len(CASES)), squeeze=False)
    for row, key in enumerate(CASES):
        hm = next(r for r in records if _find([r], "hmps_static", key, method="nk") is not None
                  and "slice" in r["result"])["result"]
        fe = _find(records, "fem_fields", key)["result"]
        s = hm["slice"]
        X = np.column_stack([s["x"], s["z"]])
        pts = np.array(_find(records, "fem_fields", key)["params"]["points"])
        vmax = max(np.max(s["von_mises"]), np.max(fe["von_mises"])) / 1e9
        for col, (xy, vm, name) in enumerate(((X + np.array(s["u"])[:, [0, 2]], s["von_mises"], "HMPS"),
                                              (pts[:, [0, 2]] + np.array(fe["u"])[:, [0, 2]], fe["von_mises"], "SVK FEM"))):
            ax = axes[row, col]
            sc_ = ax.scatter(xy[:, 0], xy[:, 1], c=np.array(vm) / 1e9, s=6, cmap="jet", vmin=0, vmax=vmax)
            ax.set_aspect("equal")
            ax.set_title(f"{key}: {name} (von Mises [GPa], mid-plane)", fontsize=9)
        fig.colorbar(sc_, ax=axes[row].tolist(), shrink=0.8)
    return fig


def report(records, quick: bool):
    df = summarize(records)
    dli = dli_summary(records)
    finest = df.loc[df.groupby("scene").l0_mm.idxmin()].set_index("scene")
    reading = ("Large deformation (Fig. 5): at the finest spacing HMPS/SVK-FEM = "
               + ", ".join(f"{k} {finest.loc[k, 'hmps_over_fem']:.3f}" for k in CASES)
               + f" (l0 = {finest.l0_mm.min():g} mm); SVK/linear FEM = "
               + ", ".join(f"{k} {finest.loc[k, 'svk_over_linear']:.3f}" for k in CASES)
               + "; the dynamic load increment ends within "
               + f"{(dli.dli_over_nk - 1).abs().max():.1e} of Newton–Krylov; FEM GCI up to "
               + ", ".join(f"{k} {df[df.scene == k].fem_gci.max():.2%}" for k in CASES) + ".")
    outs = [write_table(df, STUDY, reading, quick,
                        "HMPS: Newton–Krylov with load steps (residual 1e-6 relative to the load; 1e-4 at 1 mm). "
                        f"FEM: SVK {FEM_ELEMENT}, Newton with {LOAD_LEVELS} load steps, Richardson over h = "
                        "10/r mm. pin-pin = both pin lines held in x, y, z (axially held); pin-roller = second line "
                        "free in x. fixed-fixed: 4 particle layers clamped behind each end of the span. "
                        "The pin-pin beam carries its membrane force through a line hinge, whose local "
                        "compliance is singular (log of the mesh size): its FEM is the least converged and its "
                        "HMPS/FEM is not a convergence sequence (the pin line also sits 0, 1, 0.5 mm above "
                        "mid-depth at l0 = 4, 2, 1 mm)."),
            write_table(dli, STUDY + "_dli", "Dynamic load increment (l0 = 4 mm, ramp over 200 transit times) "
                        f"against Newton–Krylov: final ratio within {(dli.dli_over_nk - 1).abs().max():.1e}, the ramp "
                        f"path within {dli.max_path_deviation.max():.1%} of the static curve.", quick),
            save_figure(plot_fields(records, quick), STUDY, reading, quick)]
    for key in CASES:
        row = finest.loc[key]
        outs.append(save_figure(plot_curves(records, key, quick), f"load_deflection_{key}",
                                f"{key}: full-load deflection HMPS {row.hmps_m:.4g} m (l0 = {row.l0_mm:g} mm), "
                                f"SVK FEM {row.fem_svk_m:.4g} m, linear FEM {row.fem_linear_m:.4g} m.", quick))
    return outs


def regression(records) -> dict:
    out = {}
    for _, r in summarize(records).iterrows():
        out[f"{r.scene} l0={r.l0_mm:g}mm hmps/FEM"] = rel(r.hmps_over_fem, HMPS_RTOL)
        out[f"{r.scene} l0={r.l0_mm:g}mm FEM SVK/linear"] = rel(r.svk_over_linear, FEM_RTOL)
    return out
