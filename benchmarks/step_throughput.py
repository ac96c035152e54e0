"""Throughput of one explicit HMPS step, in particle-pair interactions per second.

A 40 x 40 x 40 block (64,000 particles) at re = 2.1 l0, one face clamped, the opposite
face loaded, started from a small random displacement so every kernel does real work.
Each variant is timed over enough steps to be stable, after a warm-up that compiles it:

* ``elastic``        F, S, eq. (9) force and the update (nu_MPS = 0: no viscosity pass)
* ``full``           the paper's step: + MPS viscosity (eq. 12)
* ``full+stab``      + zero-energy-mode stabilization (E_a = 0.1 E)
* ``full, 1 thread`` the full step on one thread (parallel scaling)
* ``numpy``          the same full step in plain vectorized NumPy (tests/reference/numpy_step.py)

plus the cost of one energy evaluation and one stress recovery (off the time loop).
Ratios between variants are the robust figures on a noisy machine.

    python -m benchmarks.step_throughput [--quick]
"""
import argparse
import time

import numba
import numpy as np

from hmps import ParticleModel, slab
from hmps.analysis.fields import stresses
from hmps.dynamics.integrator import Stepper
from hmps.dynamics.limit import cfl_time_step
from tests.reference.numpy_step import NumpyStep

from .report import peak_rss_mib, provenance, write_json

OUT = "reports/benchmarks/step_throughput.json"


def block(n: int, ea: float = 0.0) -> ParticleModel:
    l0 = 1e-3
    model = ParticleModel.box((n * l0,) * 3, l0, 2.1)
    model.fix(slab(0, 0, l0))
    model.add_force(slab(0, (n - 1) * l0, n * l0), (0.0, 1e3, 0.0))
    model.set_stabilization(ea)
    return model


def time_stepper(model, nu_mps, steps, repeats=3):
    """Best wall time per step over ``repeats`` runs of ``steps`` steps (after a warm-up)."""
    s = Stepper(model, cfl_time_step(model), nu_mps=nu_mps)
    s.u[:] = 1e-9 * np.random.default_rng(0).standard_normal(s.u.shape) * model.mask
    s.advance(2)
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        s.advance(steps)
        best = min(best, (time.perf_counter() - t0) / steps)
    return best, s


def main(quick: bool = False):
    n = 20 if quick else 40
    steps = 20 if quick else 100
    threads = numba.get_num_threads()
    model = block(n)
    pairs = model.pairs
    print(f"block {n}^3 = {model.n} particles, {pairs} pairs ({pairs / model.n:.1f} per particle), "
          f"re = 2.1 l0, numba threads = {threads}")
    results = {}

    def record(name, per_step):
        results[name] = {"seconds_per_step": per_step, "pairs_per_second": pairs / per_step}
        print(f"  {name:16s} {per_step * 1e3:9.3f} ms/step  {pairs / per_step / 1e6:8.1f} M pairs/s")

    record("elastic", time_stepper(model, 0.0, steps)[0])
    full, stepper = time_stepper(model, 1.0, steps)
    record("full", full)
    record("full+stab", time_stepper(block(n, ea=0.1), 1.0, steps)[0])
    numba.set_num_threads(1)
    record("full, 1 thread", time_stepper(model, 1.0, max(steps // 4, 5), repeats=2)[0])
    numba.set_num_threads(threads)
    ref = NumpyStep(model, nu_mps=1.0)
    u, v = stepper.u.copy(), stepper.v.copy()
    ref.step(u, v, stepper.dt)
    t0 = time.perf_counter()
    for _ in range(3):
        ref.step(u, v, stepper.dt)
    record("numpy", (time.perf_counter() - t0) / 3)

    t0 = time.perf_counter()
    stepper.energies()
    energy_call = time.perf_counter() - t0
    stresses(model, stepper.u)
    t0 = time.perf_counter()
    stresses(model, stepper.u)
    stress_call = time.perf_counter() - t0
    ratios = {
        "numba_full_over_numpy": results["numpy"]["seconds_per_step"] / full,
        "viscosity_cost": full / results["elastic"]["seconds_per_step"],
        "stabilization_cost": results["full+stab"]["seconds_per_step"] / full,
        "thread_speedup": results["full, 1 thread"]["seconds_per_step"] / full,
        "energy_call_in_steps": energy_call / full,
        "stress_recovery_in_steps": stress_call / full,
    }
    for k, val in ratios.items():
        print(f"  {k:26s} {val:8.2f}")
    print(f"  peak memory {peak_rss_mib():.0f} MiB")
    write_json(OUT, {"provenance": provenance(), "particles": model.n, "pairs": pairs,
                     "re_factor": 2.1, "threads": threads, "steps_timed": steps,
                     "variants": results, "ratios": ratios, "peak_rss_mib": peak_rss_mib()})
    print(f"wrote {OUT}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="20^3 block, fewer steps")
    main(parser.parse_args().quick)
