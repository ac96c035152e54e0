"""Explicit time integration of a :class:`ParticleModel` (symplectic Euler, eqs. 10-11).

``Stepper`` owns the state (u, v, t) and the work arrays, selects the kernel variant
once (viscosity and stabilization passes run only when their coefficients are
non-zero), advances in chunks and checks the state's health between chunks.
"""
from contextlib import contextmanager
import math
import time

import numba
import numpy as np

from .errors import DivergenceError, InputError
from . import kernels
from .kernels import Loads, Monitor
from .model import ParticleModel

NO_MONITOR = Monitor(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))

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


def internal_force(model: ParticleModel, u: np.ndarray, ea: float | None = None) -> np.ndarray:
    """Internal force per unit volume (eq. 9, plus stabilization) of displacement ``u``, all DOFs free."""
    phys = model.physics(0.0)
    if ea is not None:
        phys = phys._replace(stab=ea * model.material.E / (model.lambda_L * model.n0))
    H = np.empty((model.n, 3, 3))
    Q = np.empty((model.n, 3, 3))
    out = np.empty((model.n, 3))
    free = Loads(np.zeros_like(u), np.ones_like(u), 0.0)
    kernels.stress_pass(model.geometry, phys, u, H, Q)
    kernels.force_pass(model.geometry, phys, free, 1.0, u, np.zeros_like(u), H, Q, out)
    return out


def displacement_gradients(model: ParticleModel, u: np.ndarray) -> np.ndarray:
    """H_i = F_i - I for every particle, shape (n, 3, 3)."""
    H = np.empty((model.n, 3, 3))
    Q = np.empty((model.n, 3, 3))
    kernels.stress_pass(model.geometry, model.physics(0.0), u, H, Q)
    return H


class Stepper:
    """State and work arrays of one dynamic run."""

    def __init__(self, model: ParticleModel, dt: float, nu_mps: float = 0.0,
                 ramp_time: float = 0.0, monitor: Monitor = NO_MONITOR):
        if not (math.isfinite(dt) and dt > 0):
            raise InputError("dt", f"time step must be positive, got {dt!r}")
        self.model, self.dt, self.nu_mps = model, float(dt), nu_mps
        self.phys = model.physics(nu_mps)
        self.loads = model.loads(ramp_time)
        self.monitor = monitor
        n = model.n
        self.u = np.zeros((n, 3))
        self.v = np.zeros((n, 3))
        self.H = np.zeros((n, 3, 3))
        self.Q = np.zeros((n, 3, 3))
        self.force = np.zeros((n, 3))
        self.t = 0.0
        self.steps = 0
        self.wall = 0.0

    def advance(self, nsteps: int) -> np.ndarray:
        """Advance ``nsteps`` steps; returns the read-out after each of them."""
        history = np.empty(nsteps)
        t0 = time.perf_counter()
        with kernel_threads(self.model):
            kernels.advance(self.model.geometry, self.phys, self.loads, self.u, self.v, self.H,
                            self.Q, self.force, self.t, self.dt, nsteps, self.monitor, history)
        self.wall += time.perf_counter() - t0
        self.steps += nsteps
        self.t = self.steps * self.dt
        self.check_health()
        return history

    @property
    def load_scale(self) -> float:
        return kernels.load_scale(self.t, self.loads.ramp_time)

    # --- diagnostics ---------------------------------------------------------------
    def check_health(self):
        """Stop with a diagnosis if the state is non-finite or a particle is inverted (det F <= 0)."""
        if not (np.isfinite(self.u).all() and np.isfinite(self.v).all()):
            raise DivergenceError(
                f"state became non-finite by step {self.steps} (t = {self.t:.4g} s, dt = {self.dt:.4g} s): "
                "the time step is above the stability limit or the load inverts the body",
                stats={"steps": self.steps, "t": self.t})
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
        conservative = self.phys._replace(visc=0.0)
        kernels.stress_pass(m.geometry, conservative, self.u, self.H, self.Q)
        force = np.empty_like(self.u)
        kernels.force_pass(m.geometry, conservative, self.loads, self.load_scale, self.u, self.v,
                           self.H, self.Q, force)
        V = m.volume
        e = {
            "kinetic": 0.5 * m.material.rho * V * float(np.sum(self.v ** 2)),
            "strain": V * kernels.strain_energy_density_sum(self.H, m.material.mu, m.material.lam),
            "stabilization": 0.0,
            "load_work": self.load_scale * V * float(np.sum(self.loads.fext * self.loads.mask * self.u)),
            "shadow": 0.5 * self.dt * V * float(np.sum(self.v * force)),
        }
        if self.phys.stab:
            e["stabilization"] = V * kernels.stabilization_energy_density_sum(
                m.geometry, self.u, self.H, self.phys.stab)
        return e

    def residual(self) -> float:
        """Out-of-balance force (internal + current load, free DOFs, no viscosity) over the applied load."""
        m = self.model
        phys = self.phys._replace(visc=0.0)
        out = np.empty_like(self.u)
        kernels.stress_pass(m.geometry, phys, self.u, self.H, self.Q)
        kernels.force_pass(m.geometry, phys, self.loads, self.load_scale, self.u, self.v,
                           self.H, self.Q, out)
        ref = np.linalg.norm(self.loads.fext * self.loads.mask)
        return float(np.linalg.norm(out) / ref) if ref > 0 else float(np.linalg.norm(out))
