"""Command line of the studies: run them, list them.

    python -m studies run [NAME ...] [--quick] [--workers N] [--scheduler ADDRESS|local]
    python -m studies list

``run`` without names runs every study (:data:`.registry.STUDIES`) and regenerates the
reports index; with names, only those.
"""
import argparse
import json
import sys
import time

from . import registry
from .executor import run_cases
from .report import write_index


def run_study(name: str, quick: bool, workers: int = 1, scheduler=None):
    """Run one study's cases and write its outputs; returns (outputs, records)."""
    module = registry.module(name)
    records = run_cases(module.cases(quick), workers, scheduler, desc=name)
    return module.report(records, quick), records


def compute_times(name: str, records, seen: set) -> float:
    """Summed wall time of the cases of one study when they were computed (a case shared
    with an earlier study counts once)."""
    total = 0.0
    for r in records:
        key = (r["study"], r["task"], json.dumps(r["params"], sort_keys=True))
        if key not in seen:
            seen.add(key)
            total += r["wall_time"]
    return total


def run(args):
    names = args.names or list(registry.STUDIES)
    for n in names:
        if n not in registry.STUDIES:
            sys.exit(f"unknown study {n!r}; valid: {', '.join(registry.STUDIES)}")
    t0 = time.perf_counter()
    outputs, compute, seen = [], {}, set()
    for name in names:
        outs, records = run_study(name, args.quick, args.workers, args.scheduler)
        outputs += outs
        compute[name] = compute_times(name, records, seen)
        for o in outs:
            print(f"{o.path}: {o.reading}")
    write_index(outputs, args.quick, time.perf_counter() - t0, compute)
    print(f"{len(outputs)} outputs in {time.perf_counter() - t0:.0f} s "
          f"(the cases took {sum(compute.values()):.0f} s when computed)")


def list_studies(_args):
    width = max(map(len, registry.STUDIES))
    for name in registry.STUDIES:
        print(f"{name:<{width}}  {registry.description(name)}")


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m studies", description=__doc__.strip().splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run studies and write their reports")
    r.add_argument("names", nargs="*", help="study names (default: all)")
    r.add_argument("--quick", action="store_true", help="reduced sizes (minutes)")
    r.add_argument("--workers", type=int, default=1, help="local worker processes (default: in-process)")
    r.add_argument("--scheduler", default=None,
                   help="dask.distributed scheduler address, or 'local' for a local Dask cluster")
    r.set_defaults(func=run)
    sub.add_parser("list", help="list the studies").set_defaults(func=list_studies)
    args = p.parse_args(argv)
    args.func(args)
