"""Run the studies and regenerate ``reports/`` (``--quick``: the reduced set, into ``reports/quick``).

    python -m studies [--quick] [--only table1_axial,table2_shear] [--workers N] [--scheduler ADDRESS|local]
"""
import argparse
import importlib
import json
import time

from .executor import run_cases
from .report import write_index

STUDIES = ["table1_axial", "table2_shear", "table3_spacing", "fig3_viscosity", "radius_sweep", "mises_fields", "error_vs_time",
           "fig5_large_deformation", "stability_timestep", "stability_modes", "stability_incompressible",
           "stability_extreme", "stability_viscosity"]


def parser(description: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--quick", action="store_true", help="reduced sizes (minutes)")
    p.add_argument("--workers", type=int, default=1, help="local worker processes (default: in-process)")
    p.add_argument("--scheduler", default=None,
                   help="dask.distributed scheduler address, or 'local' for a local Dask cluster")
    return p


def run_study(module, quick: bool, workers: int = 1, scheduler=None):
    """Run one study module's cases and write its outputs; returns (outputs, records)."""
    name = module.__name__.rsplit(".", 1)[-1]
    records = run_cases(module.cases(quick), workers, scheduler, desc=name)
    return module.report(records, quick), records


def main_single(module):
    args = parser(module.__doc__.strip().splitlines()[0]).parse_args()
    for o in run_study(module, args.quick, args.workers, args.scheduler)[0]:
        print(f"{o.path}: {o.reading}")


def main():
    p = parser(__doc__.strip().splitlines()[0])
    p.add_argument("--only", default="", help="comma-separated study names")
    args = p.parse_args()
    names = [n for n in args.only.split(",") if n] or STUDIES
    t0 = time.perf_counter()
    outputs, compute, seen = [], {}, set()
    for name in names:
        module = importlib.import_module(f"studies.{name}")
        outs, records = run_study(module, args.quick, args.workers, args.scheduler)
        outputs += outs
        compute[name] = 0.0
        for r in records:  # a case shared by two studies counts once
            key = (r["study"], r["task"], json.dumps(r["params"], sort_keys=True))
            if key not in seen:
                seen.add(key)
                compute[name] += r["wall_time"]
        for o in outs[-1:]:
            print(f"{o.path}: {o.reading}")
    write_index(outputs, args.quick, time.perf_counter() - t0, compute)
    print(f"{len(outputs)} outputs in {time.perf_counter() - t0:.0f} s "
          f"(the cases took {sum(compute.values()):.0f} s when computed)")


if __name__ == "__main__":
    main()
