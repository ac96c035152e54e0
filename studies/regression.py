"""Regression quantities of the quick studies, and their stored baselines.

Each quick study reduces to a few named accuracy ratios with a per-quantity tolerance;
``tests/test_studies_regression.py`` recomputes them and fails if one moves beyond its
tolerance.  Baselines live in ``tests/baselines/quick_studies.json`` with the commit and
date they came from, and are regenerated only on purpose:

    python -m studies.regression --regenerate [--only table1_axial,...]

Tolerances: HMPS ratios 5e-4 relative (the static solvers stop at a residual of 1e-4
and a read-out change of 1e-6; 5e-4 leaves room for round-off of other machines and
BLAS builds, and is still far below any physical effect studied); FEM ratios 1e-4
(direct solves); observed orders 0.02 absolute; step counts 5 % (they depend on where
in a window the criterion is met); outcomes (result / clear error) and mode counts exactly.
"""
import argparse
import importlib
import json

from .cases import ROOT
from .executor import run_cases
from .report import provenance

BASELINES = ROOT / "tests" / "baselines" / "quick_studies.json"
HMPS_RTOL, FEM_RTOL, ORDER_ATOL, STEPS_RTOL = 5e-4, 1e-4, 0.02, 0.05


def _rel(value, rtol):
    return {"value": float(value), "rtol": rtol}


def table1_axial(df):
    out = {}
    for _, r in df[df.method.isin(["dr", "dli"])].iterrows():
        out[f"{r.method} delta/theory"] = _rel(r["delta/theory"], HMPS_RTOL)
        out[f"{r.method} sigma/theory"] = _rel(r["sigma/theory"], HMPS_RTOL)
    fem = df[df.method.str.startswith("fem")].iloc[0]
    out["fem delta/theory"] = _rel(fem["delta/theory"], FEM_RTOL)
    return out


def table2_shear(df):
    out = {}
    for _, r in df.iterrows():
        key = f"{r['loaded end']} {r.method.split()[0]}"
        out[f"{key} delta/theory"] = _rel(r["delta/theory"], FEM_RTOL if key.endswith("fem") else HMPS_RTOL)
    return out


def table3_spacing(df):
    mod = importlib.import_module("studies.table3_spacing")
    out = {f"L={r.L_m:g} l0={r.l0_mm:g}mm hmps/FEM": _rel(r["hmps/FEM"], HMPS_RTOL)
           for _, r in df[df.method == mod.FAST].iterrows()}
    for L, p in mod.observed_orders(df).items():
        out[f"L={L:g} observed order"] = {"value": float(p), "atol": ORDER_ATOL}
    return out


def fig3_viscosity(df):
    return {f"nu={r.nu_mps:g} steps": _rel(r.steps, STEPS_RTOL) for _, r in df.iterrows()}


def radius_sweep(df):
    return {f"{r.scene} re={r['re/l0']:g} hmps/FEM": _rel(r["hmps/FEM"], HMPS_RTOL) for _, r in df.iterrows()}


def fig5_large_deformation(df):
    out = {}
    for _, r in df.iterrows():
        out[f"{r.scene} l0={r.l0_mm:g}mm hmps/FEM"] = _rel(r.hmps_over_fem, HMPS_RTOL)
        out[f"{r.scene} l0={r.l0_mm:g}mm FEM SVK/linear"] = _rel(r.svk_over_linear, FEM_RTOL)
    return out


def stability_timestep(df):
    # the bisection brackets the limit to 0.1 %: its lower end may move by one bracket
    return {f"re={r['re/l0']:g} nu={r.nu:g} measured/estimate": {"value": float(r["measured/estimate"]), "atol": 2e-3}
            for _, r in df.iterrows()}


def stability_modes(df):
    out = {}
    for _, r in df.iterrows():
        out[f"E_a/E={r['E_a/E']:g} free near-zero modes"] = {"value": float(r.free_near_zero), "atol": 0}
        for c in (c for c in df.columns if c.endswith("tip/FEM")):
            out[f"E_a/E={r['E_a/E']:g} {c}"] = _rel(r[c], HMPS_RTOL)
    return out


def stability_incompressible(df):
    out = {}
    for _, r in df.iterrows():
        out[f"{r.scene} nu={r.nu:g} hmps/SRI"] = _rel(r["hmps/fem_sri"], HMPS_RTOL)
        out[f"{r.scene} nu={r.nu:g} hex2 full/SRI"] = _rel(r["hex2_full/sri"], FEM_RTOL)
    return out


def stability_extreme(df):
    return {f"{r.case} {r.method} gives a result": {"value": float(r.outcome == "result"), "atol": 0}
            for _, r in df.iterrows()}


def stability_viscosity(df):
    return {f"nu={r.nu_mps:g} converged": {"value": float(r.outcome == "converged"), "atol": 0}
            for _, r in df.iterrows()}


EXTRACTORS = {f.__name__: f for f in (table1_axial, table2_shear, table3_spacing, fig3_viscosity, radius_sweep,
                                      fig5_large_deformation, stability_timestep, stability_modes,
                                      stability_incompressible, stability_extreme, stability_viscosity)}


def quantities(study: str, records) -> dict:
    """Regression quantities of one quick study from its case records."""
    module = importlib.import_module(f"studies.{study}")
    return EXTRACTORS[study](module.summarize(records))


def compute(study: str, progress: bool = False) -> dict:
    module = importlib.import_module(f"studies.{study}")
    return quantities(study, run_cases(module.cases(True), progress=progress, desc=study))


def check(value: float, baseline: dict) -> bool:
    if "atol" in baseline:
        return abs(value - baseline["value"]) <= baseline["atol"]
    return abs(value - baseline["value"]) <= baseline["rtol"] * abs(baseline["value"])


def load_baselines() -> dict:
    return json.loads(BASELINES.read_text())


def regenerate(studies):
    data = load_baselines() if BASELINES.exists() else {}
    prov = provenance(0.0)
    for s in studies:
        data[s] = {"origin": f"quick study, commit {prov['commit']}, {prov['date']}, {prov['machine']}",
                   "quantities": compute(s, progress=True)}
    BASELINES.parent.mkdir(parents=True, exist_ok=True)
    BASELINES.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
    print(f"wrote {BASELINES}")


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--regenerate", action="store_true", required=True)
    p.add_argument("--only", default=",".join(EXTRACTORS))
    regenerate([s for s in p.parse_args().only.split(",") if s])
