"""Explicit time integration of a :class:`~hmps.setup.model.ParticleModel` (symplectic Euler, eqs. 10-11).

``Stepper`` owns the state (u, v, t) and the work arrays, advances in chunks through the
step kernel (:func:`hmps.kernels.step.advance`, on the model's kernel layout), checks the
state's health between chunks (non-finite state, runaway energy, inverted particles) and
gives the energies of the state (per-particle masses and material).  The fixed DOFs follow
the prescribed displacements times the load factor.
"""
from contextlib import contextmanager
import math
import time

import numba
import numpy as np

from continuum.errors import DivergenceError, InputError

from ..kernels import energy, passes, step
from ..kernels.layout import check_uniform_per_label
from ..kernels.twopass import make_work
from ..kernels.types import Monitor
from ..setup.model import ParticleModel
from .limit import critical_time_step

NO_MONITOR = Monitor(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))

# Energy guard: the kinetic energy of a run can never exceed the energy put into it (the
# initial kinetic + strain energy plus the work of the loads; viscosity only removes
# energy).  Near the stability limit the plain energy of symplectic Euler oscillates about
# the conserved modified energy by up to 1/(1 - w dt/2) (20x at 0.95 of the limit), so the
# guard allows 1e4 (two orders of magnitude in velocity): it fires only on runaway growth,
# which above the limit is a factor of >= 1.3 per step, long before the state overflows.
ENERGY_GROWTH_LIMIT = 1e4

# Below this many neighbour pairs a step is a few hundred microseconds of work and the
# kernels run on one thread: the parallel launch costs more than it saves, and on a
# loaded machine a parallel region waits for a descheduled thread (measured: 13 ms per
# step instead of ~0.1 ms for 500 particles with the second core busy).
PARALLEL_MIN_PAIRS = 50_000


@contextmanager
def kernel_threads(model: ParticleModel):
    """Run the enclosed kernels on one thread for small models, on all threads otherwise."""
    previous = numba.get_num_threads()
    numba.set_num_threads(previous if model.pairs >= PARALLEL_MIN_PAIRS else 1)
    try:
        yield
    finally:
        numba.set_num_threads(previous)


class Stepper:
    """State and work arrays of one dynamic run."""

    energy_limit = ENERGY_GROWTH_LIMIT  # set to math.inf on an instance to switch the guard off

    def __init__(self, model: ParticleModel, dt: float, nu_mps: float = 0.0,
                 ramp_time: float = 0.0, monitor: Monitor = NO_MONITOR, dt_limit: float | None = None):
        if not (math.isfinite(dt) and dt > 0):
            raise InputError("dt", f"time step must be positive, got {dt!r}")
        self.model, self.dt, self.nu_mps = model, float(dt), nu_mps
        self.phys = model.physics(nu_mps)
        self.loads = model.loads(ramp_time)
        self.layout = model.kernel_layout()
        check_uniform_per_label(self.layout, self.phys.stab_coef, "stab_coef")
        self.monitor = monitor
        n = model.n
        self.u = model.initial_state(step.load_scale(0.0, self.loads.ramp_time))
        self.v = np.zeros((n, 3))
        self.H = np.zeros((n, 3, 3))
        self.Q = np.zeros((n, 3, 3))  # work array of energies() and residual()
        self.work = make_work(n)  # the step kernel's work arrays
        self.t = 0.0
        self.steps = 0
        self.wall = 0.0
        self.dt_limit = dt_limit  # estimated stability limit, for diagnoses (computed on demand)
        self.energy_in = None  # initial energy, taken at the first advance
        self.work_peak = 0.0  # largest |work of the load| seen at a check
        self.reference = None  # the model's reference force of residuals (computed on demand)

    def advance(self, nsteps: int) -> np.ndarray:
        """Advance ``nsteps`` steps; returns the read-out after each of them."""
        history = np.empty(nsteps)
        if self.energy_in is None:
            self.energy_in = self._initial_energy()
        t0 = time.perf_counter()
        with kernel_threads(self.model):
            step.advance(self.layout, self.phys, self.loads, self.u, self.v, self.H,
                         self.work, self.t, self.dt, nsteps, self.monitor, history)
        self.wall += time.perf_counter() - t0
        self.steps += nsteps
        self.t = self.steps * self.dt
        self.check_health()
        return history

    @property
    def load_scale(self) -> float:
        return step.load_scale(self.t, self.loads.ramp_time)

    # --- diagnostics ---------------------------------------------------------------
    def _initial_energy(self) -> float:
        """Kinetic + strain (+ stabilization) energy of the state the run starts from [J]."""
        if not (np.any(self.u) or np.any(self.v)):
            return 0.0
        e = self.energies()
        return e["kinetic"] + e["strain"] + e["stabilization"]

    def kinetic_energy(self) -> float:
        """(1/2) V sum_i rho_i |v_i|^2 [J]."""
        return 0.5 * self.model.volume * float(np.sum(self.phys.rho * np.sum(self.v ** 2, axis=1)))

    def load_work(self) -> float:
        """``scale f_ext . u`` [J]: the work of the current load (exact for a load held constant)."""
        return self.load_scale * self.model.volume * float(np.sum(self.loads.fext * self.loads.mask * self.u))

    def limit_text(self) -> str:
        """'dt = ... s, estimated stability limit ... s (dt/limit = ...)' for a diagnosis."""
        if self.dt_limit is None:
            try:
                self.dt_limit = critical_time_step(self.model, self.nu_mps)
            except Exception:  # noqa: BLE001 - a diagnosis must not fail on its own estimate
                return f"dt = {self.dt:.4g} s"
        return (f"dt = {self.dt:.4g} s, estimated stability limit {self.dt_limit:.4g} s "
                f"(dt/limit = {self.dt / self.dt_limit:.3g})")

    def check_energy(self):
        """DivergenceError if the kinetic energy exceeds ENERGY_GROWTH_LIMIT x the energy supplied."""
        self.work_peak = max(self.work_peak, abs(self.load_work()))
        supplied = (self.energy_in or 0.0) + self.work_peak
        ke = self.kinetic_energy()
        if ke > self.energy_limit * supplied and ke > 0.0:
            raise DivergenceError(
                f"runaway energy by step {self.steps} (t = {self.t:.4g} s): kinetic energy {ke:.3g} J "
                f"exceeds {self.energy_limit:g} x the energy supplied ({supplied:.3g} J); stopped before "
                f"the state became non-finite: {self.limit_text()}; the time step is above the "
                "stability limit", stats={"steps": self.steps, "t": self.t, "kinetic": ke,
                                          "supplied": supplied, "dt": self.dt, "dt_limit": self.dt_limit})

    def check_health(self):
        """Stop with a diagnosis if the state is non-finite, its energy runs away, or a particle
        is inverted (det F <= 0)."""
        if not (np.isfinite(self.u).all() and np.isfinite(self.v).all()):
            raise DivergenceError(
                f"state became non-finite by step {self.steps} (t = {self.t:.4g} s, {self.limit_text()}): "
                "the time step is above the stability limit or the load inverts the body",
                stats={"steps": self.steps, "t": self.t, "dt": self.dt, "dt_limit": self.dt_limit})
        self.check_energy()
        J = np.linalg.det(self.H + np.eye(3))
        if J.min() <= 0.0:
            i = int(np.argmin(J))
            raise DivergenceError(
                f"particle {i} at X0 = {self.model.X0[i]} inverted (det F = {J[i]:.3g}) by step "
                f"{self.steps}: the load is too large for the body, or the run is unstable",
                stats={"steps": self.steps, "t": self.t})

    def energies(self) -> dict:
        """Energies at time t [J]: kinetic, strain, stabilization, work of the current load,
        and symplectic Euler's ``shadow`` term ``(dt/2) V v . f`` (f: conservative force).

        ``v`` lags half a step behind ``u``; kinetic + strain + stabilization - load_work +
        shadow is the integrator's modified energy, exactly conserved by an undamped linear
        run under a constant load, where the plain sum oscillates by ~10 %.
        The load work ``scale * f_ext . u`` is exact for a load held constant.
        """
        m = self.model
        conservative = self.phys._replace(viscous_coef=0.0)
        passes.stress_pass(m.geometry, conservative, self.u, self.H, self.Q)
        force = np.empty_like(self.u)
        passes.force_pass(m.geometry, conservative, self.loads, self.load_scale, self.u, self.v,
                           self.H, self.Q, force)
        V = m.volume
        e = {
            "kinetic": self.kinetic_energy(),
            "strain": V * energy.strain_energy_density_sum(self.H, self.phys.mu, self.phys.lam),
            "stabilization": 0.0,
            "load_work": self.load_scale * V * float(np.sum(self.loads.fext * self.loads.mask * self.u)),
            "shadow": 0.5 * self.dt * V * float(np.sum(self.v * force)),
        }
        if np.any(self.phys.stab_coef):
            e["stabilization"] = V * energy.stabilization_energy_density_sum(
                m.geometry, self.u, self.H, self.phys.stab_coef)
        return e

    def residual(self) -> float:
        """Out-of-balance force (internal + current load, free DOFs, no viscosity) over the applied load."""
        m = self.model
        phys = self.phys._replace(viscous_coef=0.0)
        out = np.empty_like(self.u)
        passes.stress_pass(m.geometry, phys, self.u, self.H, self.Q)
        passes.force_pass(m.geometry, phys, self.loads, self.load_scale, self.u, self.v,
                           self.H, self.Q, out)
        if self.reference is None:
            self.reference = m.reference_force()
        ref = self.reference
        res = float(np.linalg.norm(m.project(out)))
        return res / ref if ref > 0 else res
