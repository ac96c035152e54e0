"""Regression quantities of the quick studies, and their stored baselines.

Each quick study reduces to a few named accuracy ratios with a per-quantity tolerance
(its module's ``regression(records)``); the second test tier
(``tests/regression/test_quick_studies.py``) recomputes them and fails if one moves beyond
its tolerance.  Baselines live in ``tests/baselines/quick_studies.json`` with the commit
and date they came from, and are regenerated only on purpose:

    python -m studies.harness.regression --regenerate [--only table1_axial,...]

Tolerances: HMPS ratios 5e-4 relative (the static solvers stop at a residual of 1e-4
and a read-out change of 1e-6; 5e-4 leaves room for round-off of other machines and
BLAS builds, and is still far below any physical effect studied); FEM ratios 1e-4
(direct solves); observed orders 0.02 absolute; step counts 5 % (they depend on where
in a window the criterion is met); outcomes (result / clear error) and mode counts exactly.
"""
import argparse
import json

from . import registry
from .executor import run_cases
from .paths import ROOT
from .report import provenance

BASELINES = ROOT / "tests" / "baselines" / "quick_studies.json"
HMPS_RTOL, FEM_RTOL, ORDER_ATOL, STEPS_RTOL = 5e-4, 1e-4, 0.02, 0.05


def rel(value, rtol) -> dict:
    """A quantity compared with a relative tolerance."""
    return {"value": float(value), "rtol": rtol}


def absolute(value, atol) -> dict:
    """A quantity compared with an absolute tolerance (0: exactly)."""
    return {"value": float(value), "atol": atol}


def regression_studies() -> list:
    """The studies that define regression quantities."""
    return [n for n in registry.STUDIES if hasattr(registry.module(n), "regression")]


def compute(study: str, progress: bool = False) -> dict:
    """Regression quantities of one quick study, from its cases (cached ones read back)."""
    module = registry.module(study)
    return module.regression(run_cases(module.cases(True), progress=progress, desc=study))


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
    p.add_argument("--only", default="")
    names = [s for s in p.parse_args().only.split(",") if s] or regression_studies()
    regenerate(names)
