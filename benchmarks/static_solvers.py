"""Static solvers on the 0.16 x 0.02 x 0.02 m cantilever (re = 2.1 l0, 4 clamped layers,
P = 100 N on the end layer: linear range): the preconditioners of Newton-Krylov, today's and
the new ones, measured in the same run.

Methods (``METHODS``):

* ``schwarz_old``, ``bj_old``: two-level slab Schwarz and block Jacobi as they are at commit
  ``BASELINE`` (the code before the lattice multigrid and the step-kernel tangent product),
  imported from a pinned checkout (:mod:`benchmarks.pinned`): the baselines;
* ``schwarz``, ``bj``, ``pardiso``: the same kinds in today's code;
* ``multigrid``: the lattice multigrid (:mod:`hmps.static.multigrid`), for E_a > 0.

Default run (``python -m benchmarks.static_solvers``): l0 = 4, 2, 1 mm, E_a = 0 and 0.1 for every
method (multigrid: E_a > 0 only, plus E_a = 0 at 4 and 2 mm), E_a = 0.01 and 1 for multigrid and
schwarz_old; each at tol_res 1e-3 and 1e-4, against a tight reference tip (PARDISO to 1e-10 up
to 2 mm, slab Schwarz to 1e-9 below).  "Time to the tip" is the cheapest run of a method whose
tip is within ``TIP_TOL`` (relative) of the reference.  ``--sizes 5e-4 --methods ...`` adds runs
at 0.5 mm to the stored report (a run replaces the stored one with the same case, l0, E_a,
method, tolerance and threads); ``--threads 2`` runs with two threads (the 1 -> 2 speed-up);
``--quarter`` runs the multigrid at 0.25 mm (4.1M particles), on one and on two threads, into
``static_solvers_quarter.json``;
``--loadpath 4e-3,2e-3`` the fixed-fixed beam of Fig. 5 (P = 210 kN, 10 load steps).

Every run is its own spawned process (its peak RSS its own) with the threads of Numba, MKL,
OpenMP and OpenBLAS set by ``--threads``; it first solves a 5 mm model (kernels compiled or
loaded from the cache) and then times the solve: process CPU seconds and wall seconds, with
the load average before and after, and its commit.  The relaxation comparison (DR / KD / ADR
against Newton-Krylov) is ``benchmarks/static_relaxation.py``, stored in the same file.

    python -m benchmarks.static_solvers [--sizes 4e-3,2e-3,1e-3] [--eas 0,0.1] [--methods bj_old,multigrid]
                                        [--tols 1e-3,1e-4] [--threads 1] [--quarter] [--loadpath 4e-3]
"""
import argparse
import json
import multiprocessing as mp
import os
import time

from .report import peak_rss_mib, provenance, write_json

OUT = "reports/benchmarks/static_solvers.json"
OUT_QUARTER = "reports/benchmarks/static_solvers_quarter.json"
BASELINE = "675fd53"  # today's slab Schwarz and block Jacobi: the code before the multigrid
L, B, P = 0.16, 0.02, 100.0
THREAD_VARS = ("NUMBA_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")
TIP_TOL = 1e-6
FORMAT = 2  # the report's protocol version (runs of another are dropped)
METHODS = {  # name: (preconditioner kind, code)
    "bj_old": ("blockjacobi", "baseline"), "schwarz_old": ("schwarz", "baseline"),
    "bj": ("blockjacobi", "today"), "schwarz": ("schwarz", "today"), "pardiso": ("pardiso", "today"),
    "multigrid": ("multigrid", "today"),
}
INFO_KEYS = ("preconditioner", "setup_time", "setup_cpu_time", "nnz_factor", "factor_mb", "pardiso_peak_mb",
             "factor_gflop", "factorizations", "slabs", "local_dofs_max", "coarse_dofs", "refreshes",
             "linear_solve_time", "threads", "levels", "grids", "stencil_mb", "fine_s", "galerkin_fine_s",
             "coarse_s", "lmax", "fallback")
SUMMARY_KEYS = ("tol", "cpu_s", "wall_s", "setup_cpu_s", "setup_wall_s", "krylov_total", "krylov",
                "newton_iterations", "tip_error", "peak_rss_mib", "load_before", "load_after", "commit")


def package(code):
    """The ``hmps`` package of ``code``: "today" (this tree) or "baseline" (commit BASELINE, pinned)."""
    if code == "baseline":
        from .pinned import load
        return load("hmps", BASELINE)
    import hmps
    return hmps


def cantilever(l0, hm=None):
    import importlib
    hm = hm or package("today")
    readout = importlib.import_module(hm.__name__ + ".analysis.readout")
    m = hm.ParticleModel.box((L, B, B), l0, 2.1)
    m.fix(hm.slab(0, 0, 4 * l0))
    m.add_force(hm.slab(0, L - l0, L), (0.0, 0.0, -P))
    return m, readout.region_monitor(m, hm.slab(0, L - l0, L), "z")


def fixed_fixed(l0, hm=None):
    from studies.adapters.run_hmps import build_model, displacement_monitor
    from studies.scenes import midspan_beam
    scene = midspan_beam(supports="fixed-fixed", force=210e3)
    model = build_model(scene, l0)
    return model, displacement_monitor(model, scene.readouts["mid"])


CASES = {"cantilever": cantilever, "fixed_fixed": fixed_fixed}


def machine() -> dict:
    """CPU model, memory, package versions, commit."""
    out = provenance()
    try:
        with open("/proc/cpuinfo") as fh:
            out["cpu_model"] = next((ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name")), None)
    except OSError:
        out["cpu_model"] = None
    out["mem_total_gb"] = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2 ** 30
    import importlib.metadata as md
    out["packages"] = {}
    for name in ("numpy", "scipy", "numba", "pypardiso", "mkl", "threadpoolctl", "pyamg"):
        try:
            out["packages"][name] = md.version(name)
        except md.PackageNotFoundError:
            out["packages"][name] = None
    return out


def _rss_now():
    with open("/proc/self/status") as fh:
        return next((float(ln.split()[1]) / 1024 for ln in fh if ln.startswith("VmRSS:")), None)


def run_one(spec):
    """One timed solve in this (spawned) process: ``spec`` = case, l0, method, tol, ea, load_steps."""
    import importlib
    kind, code = METHODS[spec["method"]]
    hm = package(code)
    static = importlib.import_module(hm.__name__ + ".static")
    prov = provenance()
    out = dict(spec, load_before=os.getloadavg()[0], commit=BASELINE if code == "baseline" else prov["commit"],
               dirty=None if code == "baseline" else prov["dirty"])
    kw = dict(preconditioner=kind, max_krylov=60000, ea=spec.get("ea", 0.0))
    try:  # compile (or load from the cache) on a tiny model first (the multigrid: with a stencil level)
        m5, t5 = CASES[spec["case"]](5e-3 if spec["case"] == "cantilever" else 4e-3, hm)
        warm = {"preconditioner_options": {"coarse_dofs": 30}} if kind == "multigrid" else {}
        static.solve_static(m5, t5, "nk", tol_res=1e-3, load_steps=1, **kw, **warm)
    except Exception as e:  # noqa: BLE001
        out["warmup_error"] = f"{type(e).__name__}: {e}"
    t0 = time.perf_counter()
    model, mon = CASES[spec["case"]](spec["l0"], hm)
    out.update(n=model.n, ndof_free=int(model.mask.sum()), model_build_s=time.perf_counter() - t0,
               rss_model_mib=_rss_now())
    import numba
    out["numba_threads"] = numba.get_num_threads()
    c0, w0 = time.process_time(), time.perf_counter()
    try:
        r = static.solve_static(model, mon, "nk", tol_res=spec["tol"], load_steps=spec.get("load_steps", 1), **kw)
        out.update(cpu_s=time.process_time() - c0, wall_s=time.perf_counter() - w0, tip=r.readout,
                   residual=r.residual, newton_iterations=r.iterations, krylov_total=r.steps,
                   krylov=r.info["krylov_iterations"], tangent_products=r.info["tangent_products"],
                   precond={k: r.info[k] for k in INFO_KEYS if k in r.info},
                   setup_cpu_s=r.info.get("setup_cpu_time"), setup_wall_s=r.info.get("setup_time"))
    except Exception as e:  # noqa: BLE001 - report the failure, keep the benchmark going
        out.update(error=f"{type(e).__name__}: {e}", cpu_s=time.process_time() - c0, wall_s=time.perf_counter() - w0)
    out["peak_rss_mib"] = peak_rss_mib()
    out["load_after"] = os.getloadavg()[0]
    return out


def _child_threads(threads):
    for v in THREAD_VARS:
        os.environ[v] = str(threads)


def spawn(spec):
    ctx = mp.get_context("spawn")
    with ctx.Pool(1, initializer=_child_threads, initargs=(spec.get("threads", 1),)) as pool:
        r = pool.map(run_one, [spec])[0]
    print({k: r.get(k) for k in ("case", "l0", "ea", "method", "tol", "threads", "n", "cpu_s", "wall_s",
                                 "setup_wall_s", "krylov_total", "tip", "peak_rss_mib", "load_before", "error")},
          flush=True)
    return r


def key(r):
    return (r["case"], r["l0"], r.get("ea", 0.0), r["method"], r["tol"], r.get("threads", 1), r.get("label"))


class Report:
    """The stored runs of ``path``; ``add`` replaces a run of the same key and rewrites the file."""

    def __init__(self, path):
        self.path = path
        try:
            with open(path) as fh:
                self.data = json.load(fh)
        except (OSError, ValueError):
            self.data = {}
        if self.data.get("format") != FORMAT:  # runs of an earlier protocol: not comparable
            self.data = {k: v for k, v in self.data.items() if k == "relaxation_comparison"}
        self.data.update(format=FORMAT, machine=machine(), protocol=__doc__, tip_tolerance=TIP_TOL,
                         baseline_commit=BASELINE, case={"L": L, "b": B, "P": P, "re_factor": 2.1})
        self.data.setdefault("runs", [])

    def add(self, run):
        self.data["runs"] = [r for r in self.data["runs"] if key(r) != key(run)] + [run]
        self.save()

    def reference(self, l0, ea):
        return next((r for r in self.data["runs"] if r.get("label") == "ref" and r["l0"] == l0
                     and r.get("ea", 0.0) == ea and "tip" in r), None)

    def save(self):
        self.data["summary"] = summarize(self.data["runs"])
        write_json(self.path, self.data)


def references(l0, ea):
    """The method and tolerance of the tight reference at (l0, E_a)."""
    if l0 >= 2e-3:
        return "pardiso", 1e-10
    if l0 >= 1e-3:
        return "schwarz", 1e-9
    return ("multigrid", 1e-9) if ea > 0 else ("schwarz", 1e-8)


def default_methods(l0, ea):
    if ea in (0.0, 0.1):
        names = ["bj_old", "schwarz_old", "bj", "schwarz", "pardiso", "multigrid"]
        if ea == 0.0 and l0 < 2e-3:
            names.remove("multigrid")  # E_a = 0: the multigrid's iterations grow with 1/l0
    else:
        names = ["schwarz_old", "multigrid"]
    return [m for m in names if not (m == "pardiso" and l0 < 2e-3)]  # the 1 mm factor: ~360 CPU s, 8.5 GB


def run_cantilever(report, sizes, eas, methods, tols, threads):
    for l0 in sizes:
        for ea in eas:
            ref = report.reference(l0, ea)
            if ref is None:
                meth, tol = references(l0, ea)
                ref = spawn(dict(case="cantilever", l0=l0, ea=ea, method=meth, tol=tol, threads=1, label="ref"))
                report.add(ref)
            for name in methods or default_methods(l0, ea):
                for tol in tols:
                    r = spawn(dict(case="cantilever", l0=l0, ea=ea, method=name, tol=tol, threads=threads,
                                   label=name))
                    if "tip" in r and "tip" in ref:
                        r["tip_error"] = abs(r["tip"] / ref["tip"] - 1)
                    report.add(r)


def summarize(runs) -> dict:
    """Per E_a, l0 and method (and threads): the cheapest run meeting the tip tolerance, its
    speed-up over schwarz_old (CPU and wall); the growth of the CG iterations per halving;
    the issue's goals."""
    best = {}
    for r in runs:
        if r["case"] != "cantilever" or r.get("label") == "ref" or "error" in r:
            continue
        k = (r.get("ea", 0.0), r["l0"], r["method"], r.get("threads", 1))
        if r.get("tip_error") is not None and r["tip_error"] <= TIP_TOL and \
                (k not in best or r["cpu_s"] < best[k]["cpu_s"]):
            best[k] = r
    out = {"cantilever": {}, "iterations": {}, "goals": {}}
    for (ea, l0, meth, th), r in sorted(best.items(), key=lambda kv: (kv[0][0], -kv[0][1], kv[0][2], kv[0][3])):
        base = best.get((ea, l0, "schwarz_old", 1))
        row = {k: r.get(k) for k in SUMMARY_KEYS}
        row["speedup_wall_vs_schwarz_old"] = base["wall_s"] / r["wall_s"] if base else None
        row["speedup_cpu_vs_schwarz_old"] = base["cpu_s"] / r["cpu_s"] if base else None
        name = meth if th == 1 else f"{meth} ({th} threads)"
        out["cantilever"].setdefault(f"ea={ea:g}", {}).setdefault(f"{l0 * 1e3:g}mm", {})[name] = row
    for (ea, l0, meth, th), r in best.items():
        if th == 1:
            out["iterations"].setdefault(f"ea={ea:g}", {}).setdefault(meth, {})[f"{l0 * 1e3:g}mm"] = \
                {"tol": r["tol"], "krylov_total": r["krylov_total"], "first_solve": r["krylov"][0]}
    out["goals"] = goals(best, runs)
    return out


def goals(best, runs) -> dict:
    g = {}
    for ea in sorted({k[0] for k in best if k[0] >= 0.01}):
        seq = {l0: r for (e, l0, m, th), r in best.items() if e == ea and m == "multigrid" and th == 1}
        its = {r["l0"]: r["krylov_total"] for r in runs if r["case"] == "cantilever" and r["method"] == "multigrid"
               and r.get("ea") == ea and r["tol"] == 1e-4 and r.get("threads", 1) == 1 and "error" not in r}
        if len(its) >= 2:
            g[f"ea={ea:g} multigrid CG iterations (tol_res 1e-4) within 1.5x"] = {
                "met": max(its.values()) <= 1.5 * min(its.values()),
                "krylov_total": {f"{k * 1e3:g}mm": v for k, v in sorted(its.items(), reverse=True)}}
        if 1e-3 in seq:
            r = seq[1e-3]
            g[f"ea={ea:g} 1mm under 5 s"] = {"met": r["wall_s"] < 5.0, "wall_s": r["wall_s"], "cpu_s": r["cpu_s"],
                                            "tip_error": r["tip_error"]}
        if 5e-4 in seq:
            r = seq[5e-4]
            g[f"ea={ea:g} 0.5mm under 60 s and 3 GB"] = {"met": r["wall_s"] < 60 and r["peak_rss_mib"] < 3 * 1024,
                                                        "wall_s": r["wall_s"], "peak_rss_mib": r["peak_rss_mib"]}
    for l0 in sorted({k[1] for k in best if k[0] == 0.0}, reverse=True):
        base = best.get((0.0, l0, "schwarz_old", 1))
        new = [r for (e, x, m, th), r in best.items() if e == 0.0 and x == l0 and not m.endswith("_old")]
        if base and new:
            f = min(new, key=lambda r: r["wall_s"])
            g[f"ea=0 {l0 * 1e3:g}mm at least today's slab Schwarz"] = {
                "met": f["wall_s"] <= base["wall_s"], "best": f["method"], "wall_s": f["wall_s"],
                "schwarz_old_wall_s": base["wall_s"]}
    return g


def quarter(tol, out, ea=0.1):
    """The multigrid at 0.25 mm (4.1M particles) on one and on two threads, in this run: time,
    iterations, peak memory, the 1 -> 2 thread speed-up."""
    data = {"machine": machine(), "protocol": __doc__, "case": {"L": L, "b": B, "P": P, "re_factor": 2.1}, "runs": []}
    for threads in (1, 2):
        data["runs"].append(spawn(dict(case="cantilever", l0=2.5e-4, ea=ea, method="multigrid", tol=tol,
                                       threads=threads, label="quarter")))
    one, two = data["runs"]
    ok = [r for r in data["runs"] if "error" not in r]
    data["goal_under_20_min_and_16_GB"] = {
        "met": len(ok) == 2 and all(r["model_build_s"] + r["wall_s"] < 1200 and r["peak_rss_mib"] < 16 * 1024
                                    for r in ok),
        "build_plus_solve_s": [r.get("model_build_s", 0) + r.get("wall_s", 0) for r in data["runs"]],
        "peak_rss_mib": [r.get("peak_rss_mib") for r in data["runs"]]}
    if len(ok) == 2:
        data["speedup_1_to_2_threads"] = {"solve_wall": one["wall_s"] / two["wall_s"],
                                          "model_build": one["model_build_s"] / two["model_build_s"]}
    write_json(out, data)


def main(a):
    floats = lambda s: [float(x) for x in s.split(",") if x]  # noqa: E731
    if a.quarter:
        quarter(floats(a.tols)[0], a.out if a.out != OUT else OUT_QUARTER)
        return
    report = Report(a.out)
    run_cantilever(report, floats(a.sizes), floats(a.eas), [m for m in a.methods.split(",") if m] or None,
                   floats(a.tols), a.threads)
    for l0 in floats(a.loadpath):
        for name in ("bj", "pardiso", "schwarz", "schwarz_old"):
            report.add(spawn(dict(case="fixed_fixed", l0=l0, method=name, tol=1e-6, load_steps=10, label=name)))
    print(json.dumps(report.data["summary"]["goals"], indent=1, default=str))


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="4e-3,2e-3,1e-3")
    ap.add_argument("--eas", default="0,0.1,0.01,1")
    ap.add_argument("--methods", default="", help="methods to run (default: default_methods)")
    ap.add_argument("--tols", default="1e-3,1e-4")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--quarter", action="store_true", help="the multigrid at 0.25 mm")
    ap.add_argument("--loadpath", default="", help="fixed-fixed beam, 10 load steps, at these spacings")
    ap.add_argument("--out", default=OUT, help="the report (--quarter: static_solvers_quarter.json)")
    main(ap.parse_args())
