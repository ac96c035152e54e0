"""Static solvers on the cantilever 0.16 x 0.02 x 0.02 m (re = 2.1 l0, 4 clamped layers,
P = 100 N on the end layer: linear range), at several spacings.

For each spacing: the converged reference (Newton-Krylov, residual 1e-9), then each
solver's wall time to a tip deflection within 1e-4 (relative) of it:

* ``nk-*``: Newton-Krylov runs stopped at residual ``tol_res`` (their tip checked);
* ``kd``, ``adr``: the run to tol_res 1e-6; the time to 1e-4 is the wall time at the last
  step whose read-out was outside the band (cost per step x steps, the loop is uniform);
* ``dr`` (the paper's viscous DR, baseline): a short run of ``Stepper`` at the best nu_MPS
  of a scan; the decay rate of the tip error's envelope is fitted and the steps to 1e-4
  extrapolated, times the measured cost per step.

Every (spacing, solver) runs in its own spawned process so its peak memory is its own.

    python -m benchmarks.static_solvers [--sizes 2.5e-3,2e-3,1.25e-3,1e-3] [--quick]
"""
import argparse
import math
import multiprocessing as mp
import time

import numpy as np

from .report import peak_rss_mib, provenance, write_json

OUT = "reports/benchmarks/static_solvers.json"
L, B, P = 0.16, 0.02, 100.0


def cantilever(l0):
    from hmps import ParticleModel, slab
    from hmps.readout import region_average
    m = ParticleModel.box((L, B, B), l0, 2.1)
    m.fix(slab(0, 0, 4 * l0))
    m.add_force(slab(0, L - l0, L), (0.0, 0.0, -P))
    return m, region_average(m, slab(0, L - l0, L), "z")


def steps_into_band(history, ref, tol=1e-4):
    bad = np.flatnonzero(np.abs(history - ref) > tol * abs(ref))
    return int(bad[-1] + 1) if bad.size else 0


def run_one(args):
    l0, name, ref = args
    from hmps.static import solve_static
    if not name.startswith("dr"):  # compile (or load from cache) on a tiny model first
        try:
            m5, t5 = cantilever(5e-3)
            kw = {} if name in ("kd", "adr") else dict(preconditioner=name.split(":")[1], tol_res=1e-3)
            solve_static(m5, t5, "nk" if name.startswith("nk") else name, **kw)
        except Exception:
            pass
    model, tip = cantilever(l0)
    t0 = time.perf_counter()
    out = {"l0": l0, "n": model.n, "solver": name}
    try:
        if name.startswith("nk"):
            _, pc, tol = name.split(":")
            r = solve_static(model, tip, "nk", preconditioner=pc, tol_res=float(tol), max_krylov=20000)
            out.update(r.stats, tip=r.readout, time_to_tol=r.wall_time,
                       krylov=r.info["krylov_iterations"], setup_time=r.info["setup_time"])
        elif name in ("kd", "adr"):
            r = solve_static(model, tip, name, tol_u=1e-7, tol_res=1e-6, max_steps=400_000)
            k = steps_into_band(r.history, ref)
            out.update(r.stats, tip=r.readout, steps_to_tol=k,
                       time_to_tol=r.info["setup_time"] + (r.wall_time - r.info["setup_time"]) * k / r.steps)
        elif name.startswith("dr"):
            out.update(dr_extrapolated(model, tip, ref, float(name.split(":")[1])))
    except Exception as e:  # report the failure, keep the benchmark going
        out["error"] = f"{type(e).__name__}: {e}"
    out["wall_total"] = time.perf_counter() - t0
    out["peak_rss_mib"] = peak_rss_mib()
    if "u" in out:
        del out["u"]
    return out


def dr_extrapolated(model, tip, ref, nu_mps, nsteps=None):
    """Viscous DR (step load): cost per step and the envelope decay of the tip error."""
    from hmps.integrator import Stepper
    from hmps.static import choose_time_step
    from hmps.stability import DEFAULT_COURANT
    dt = choose_time_step(model, nu_mps, None, DEFAULT_COURANT)
    s = Stepper(model, dt, nu_mps=nu_mps, monitor=tip)
    s.advance(10)
    nsteps = nsteps or int(min(60_000, 4e8 / model.n))
    t0 = time.perf_counter()
    h = s.advance(nsteps)
    per_step = (time.perf_counter() - t0) / nsteps
    err = np.abs(h - ref) / abs(ref)
    # envelope: maxima over blocks of 1/20 of the run; fit log-linear on the second half
    blocks = np.array_split(err, 20)
    env = np.array([b.max() for b in blocks])
    idx = np.cumsum([0] + [len(b) for b in blocks[:-1]]) + np.array([len(b) // 2 for b in blocks])
    sel = slice(10, 20)
    slope, icpt = np.polyfit(idx[sel], np.log(env[sel]), 1)
    rate = -slope
    steps = (icpt - math.log(1e-4)) / rate if rate > 0 else math.inf
    return {"nu_mps": nu_mps, "dt": dt, "steps_measured": nsteps, "seconds_per_step": per_step,
            "final_error_measured": float(env[-1]), "decay_rate_per_step": rate,
            "steps_to_tol_extrapolated": steps, "time_to_tol": steps * per_step, "extrapolated": True}


def main(sizes, nus, quick=False):
    ctx = mp.get_context("spawn")
    results = {"provenance": provenance(), "case": {"L": L, "b": B, "P": P, "re_factor": 2.1},
               "runs": []}
    for l0 in sizes:
        with ctx.Pool(1) as pool:
            refrun = pool.map(run_one, [(l0, "nk:jacobi:1e-9", None)])[0]
        ref = refrun.get("tip")
        results["runs"].append(refrun)
        print(refrun, flush=True)
        names = ["nk:jacobi:1e-6", "nk:fem:1e-6", "kd", "adr"] + [f"dr:{nu * l0 / 1e-3:g}" for nu in nus]
        if l0 >= 2e-3:
            names.insert(2, "nk:tangent:1e-6")
        for name in names:
            with ctx.Pool(1) as pool:
                r = pool.map(run_one, [(l0, name, ref)])[0]
            r["tip_error"] = abs(r["tip"] / ref - 1) if "tip" in r else None
            results["runs"].append(r)
            print({k: r.get(k) for k in ("l0", "n", "solver", "time_to_tol", "steps", "iterations",
                                         "force_evaluations", "residual", "tip_error", "peak_rss_mib",
                                         "nu_mps", "steps_to_tol_extrapolated", "error")}, flush=True)
            write_json(OUT, results)
    write_json(OUT, results)


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="2.5e-3,2e-3,1.25e-3,1e-3")
    ap.add_argument("--nus", default="1,3,10", help="nu_MPS scan at l0 = 1 mm, scaled with l0")
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    main([float(x) for x in a.sizes.split(",")], [float(x) for x in a.nus.split(",")], a.quick)
