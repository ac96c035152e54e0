"""Regression quantities of the quick studies, and their stored baselines.

Each quick study reduces to a few named accuracy ratios with a per-quantity tolerance
(its module's ``regression(records)``); the second test tier
(``tests/regression/test_quick_studies.py``, ``make test-regression``) recomputes every
regression study's quick cases from scratch (in temporary folders, all studies' cases
together on every core, longest first) and fails if a quantity moves beyond its
tolerance.  Baselines live in ``tests/baselines/quick_studies.json`` with the commit,
code version and date they came from, and are regenerated only on purpose::

    python -m studies.harness.regression --regenerate [--only table1_axial,...] [--workers N]

Comparing what the case cache holds now (e.g. after ``make studies-quick``) with the
baselines, without computing anything::

    python -m studies.harness.regression --check [--only ...] [--any-version]
    (or: python -m studies regression --check; make check-regression)

Tolerances: HMPS ratios 5e-4 relative (the static solvers stop at a residual of 1e-4
and a read-out change of 1e-6; 5e-4 leaves room for round-off of other machines and
BLAS builds and Numba thread counts, and is still far below any physical effect studied);
FEM ratios 1e-4 (direct solves); observed orders 0.02 absolute; step counts 5 % (they
depend on where in a window the criterion is met); Krylov iteration counts 5 % but at least one
iteration (:func:`count`: a CG run that meets its tolerance within round-off of the last iterate
ends one iteration earlier or later under another summation order: PARDISO's and Numba's
threads, another BLAS; a count of 3 cannot move by 5 %); outcomes (result / clear error) and
mode counts exactly.
"""
import argparse
import math
import sys

from . import jsonio, paths, registry
from .cases import load_cached
from .executor import run_groups
from .paths import ROOT
from .report import provenance_of_run

BASELINES = ROOT / "tests" / "baselines" / "quick_studies.json"
HMPS_RTOL, FEM_RTOL, ORDER_ATOL, STEPS_RTOL = 5e-4, 1e-4, 0.02, 0.05


def rel(value, rtol) -> dict:
    """A quantity compared with a relative tolerance."""
    return {"value": float(value), "rtol": rtol}


def count(value, rtol=STEPS_RTOL) -> dict:
    """An iteration count: ``rtol`` of it, but at least one iteration (module docstring)."""
    return absolute(value, max(1.0, rtol * float(value)))


def absolute(value, atol) -> dict:
    """A quantity compared with an absolute tolerance (0: exactly)."""
    return {"value": float(value), "atol": atol}


def regression_studies(errors: dict | None = None) -> list:
    """The studies that define regression quantities.  A study that cannot be imported raises,
    or, given ``errors``, is recorded there (name -> message) and left out."""
    out = []
    for n in registry.STUDIES:
        try:
            module = registry.module(n)
        except Exception as e:  # noqa: BLE001
            if errors is None:
                raise
            errors[n] = f"{type(e).__name__}: {e}"
            continue
        if hasattr(module, "regression"):
            out.append(n)
    return out


def compute_all(studies, workers="auto", progress: bool = False) -> dict:
    """``{study: quantities}`` of the quick studies, their cases run together (cached ones read back)."""
    modules = {s: registry.module(s) for s in studies}
    records = run_groups({s: m.cases(True) for s, m in modules.items()}, workers, progress=progress, desc="regression")
    return {s: modules[s].regression(records[s]) for s in studies}


def check(value, baseline: dict) -> bool:
    """True if ``value`` is within the baseline's tolerance (a missing value never is)."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return False
    if "atol" in baseline:
        return abs(value - baseline["value"]) <= baseline["atol"]
    return abs(value - baseline["value"]) <= baseline["rtol"] * abs(baseline["value"])


NEW = "new quantity (not in the baseline)"


def compare(study: str, got: dict, baselines: dict) -> list:
    """Problems of one study's quantities against its baseline (empty: it matches)."""
    base = baselines[study]["quantities"]
    out = [f"{k}: {NEW}" for k in got if k not in base]
    out += [f"{k}: missing (in the baseline)" for k in base if k not in got]
    for k in base:
        if k in got and not check(got[k]["value"], base[k]):
            tol = f"atol {base[k]['atol']:g}" if "atol" in base[k] else f"rtol {base[k]['rtol']:g}"
            out.append(f"{k}: {got[k]['value']!r} against baseline {base[k]['value']!r} ({tol})")
    return out


def load_baselines() -> dict:
    return jsonio.read_json(BASELINES) or {}


def cached_records(study: str, any_version: bool = False):
    """(records, missing case names) of the quick cases of ``study`` in the current cache, of the
    current code version (or, ``any_version``, whatever version each file holds)."""
    cache = paths.cache()
    cases = registry.module(study).cases(True)
    if any_version:
        records = {c: r if isinstance(r := jsonio.read_json(c.path(cache)), dict)
                   and r.get("params") == jsonio.roundtrip(c.params) else None for c in cases}
    else:
        records = {c: load_cached(c, cache) for c in cases}
    missing = [c.name for c, r in records.items() if r is None]
    return (None, missing) if missing else (records, [])


def check_cache(studies, any_version: bool = False) -> int:
    """Compare the cached quick records with the baselines, computing nothing; 0 if all match."""
    baselines, bad = load_baselines(), 0
    print(f"cache {paths.cache()}"
          f"{' (records of any code version accepted)' if any_version else ''}, "
          f"baselines {BASELINES.relative_to(ROOT)}")
    for s in studies:
        if s not in baselines:
            print(f"{s}: NO BASELINE")
            bad += 1
            continue
        records, missing = cached_records(s, any_version)
        if records is None:
            print(f"{s}: NOT IN THE CACHE ({len(missing)} of its quick cases missing"
                  f"{'' if any_version else ' for this code version'}; run `python -m studies run {s} --quick`)")
            bad += 1
            continue
        stale = sorted(c.name for c, r in records.items() if r.get("code_version") != c.version)
        if any_version and stale:
            print(f"{s}: {len(stale)} records of an older code version: {', '.join(stale[:5])}"
                  f"{' ...' if len(stale) > 5 else ''}")
        problems = compare(s, registry.module(s).regression(records), baselines)
        n = len(baselines[s]["quantities"])
        moved = [p for p in problems if not p.endswith(NEW)]
        verdict = "MOVED" if moved else "NEW QUANTITIES" if problems else "ok"
        print(f"{s}: {verdict} ({n - len(moved)} of {n} baseline quantities within tolerance"
              f"{f', {len(problems) - len(moved)} new' if len(problems) > len(moved) else ''})")
        for p in problems:
            print(f"    {p}")
        bad += bool(problems)
    return 1 if bad else 0


def regenerate(studies, workers="auto"):
    data = load_baselines() if BASELINES.exists() else {}
    prov = provenance_of_run()
    got = compute_all(studies, workers, progress=True)
    for s in studies:
        data[s] = {"origin": f"quick study, commit {prov['commit']}{' (dirty)' if prov['dirty'] else ''}, "
                             f"{prov['date']}, {prov['machine']}",
                   "quantities": got[s]}
    jsonio.write_json(BASELINES, data, indent=1, sort_keys=True)
    print(f"wrote {BASELINES}")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m studies.harness.regression", description=__doc__.splitlines()[0])
    mode = p.add_mutually_exclusive_group(required=True)
    mode.add_argument("--check", action="store_true",
                      help="compare the quick records in the case cache with the baselines (computes nothing)")
    mode.add_argument("--regenerate", action="store_true", help="recompute the quick studies and rewrite baselines")
    p.add_argument("--only", default="", help="comma-separated studies (default: every regression study)")
    p.add_argument("--any-version", action="store_true",
                   help="for --check: accept cached records of an older code version (to see what moved)")
    p.add_argument("--workers", default="auto", help="for --regenerate: worker processes, N or auto")
    args = p.parse_args(argv)
    broken = {}
    valid = regression_studies(broken)
    for n, e in broken.items():
        print(f"{n}: CANNOT BE IMPORTED ({e})")
    names = [s for s in args.only.split(",") if s] or valid
    unknown = [s for s in names if s not in valid]
    if unknown:
        p.exit(2, f"{p.prog}: not regression studies: {', '.join(unknown)}; valid: {', '.join(valid)}\n")
    if args.check:
        return max(check_cache(names, args.any_version), 1 if broken and not args.only else 0)
    regenerate(names, args.workers if args.workers == "auto" else int(args.workers))
    return 0


if __name__ == "__main__":
    sys.exit(main())
