"""Time-step limit: the estimate separates stable from unstable runs, the solver refuses
a step above it, and a blow-up stops with a diagnosis instead of NaNs."""
import numpy as np
import pytest

from hmps import DivergenceError, InputError, ParticleModel, slab
from hmps.dynamics.integrator import Stepper
from hmps.analysis.readout import region_monitor
from hmps.dynamics.limit import critical_time_step
from hmps.static import solve_dynamic


def clamped_block(re_factor=2.1, ea=0.0):
    model = ParticleModel.box((7e-3, 6e-3, 6e-3), 1e-3, re_factor)
    model.fix(slab(0, 0, 1e-3))
    model.set_stabilization(ea)
    return model


def run_from_noise(model, dt, steps=3000):
    s = Stepper(model, dt)
    s.u[:] = 1e-9 * np.random.default_rng(0).standard_normal(s.u.shape) * model.mask
    for _ in range(steps // 500):
        s.advance(500)
    return s


@pytest.mark.parametrize("re_factor,ea", [(2.1, 0.0), (3.0, 0.0), (2.1, 1.0)])
def test_estimated_limit_separates_stable_from_unstable(re_factor, ea):
    model = clamped_block(re_factor, ea)
    dt_crit = critical_time_step(model)
    s = run_from_noise(model, 0.95 * dt_crit)
    assert np.abs(s.u).max() < 1e-7  # bounded: started at 1e-9 * N(0,1)
    with pytest.raises(DivergenceError, match="non-finite|inverted"):
        run_from_noise(model, 1.05 * dt_crit)


def test_viscosity_lowers_the_limit():
    model = clamped_block()
    assert critical_time_step(model, nu_mps=20.0) < 0.5 * critical_time_step(model)


def test_requested_step_above_limit_is_refused():
    model = clamped_block()
    model.add_force(slab(0, 6e-3, 7e-3), (0.0, 1.0, 0.0))
    mon = region_monitor(model, slab(0, 6e-3, 7e-3), "y")
    with pytest.raises(InputError, match="dt"):
        solve_dynamic(model, mon, dt=1.1 * critical_time_step(model, 1.0), nu_mps=1.0)
