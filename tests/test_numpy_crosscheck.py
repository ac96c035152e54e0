"""The Numba kernels against an independent plain-NumPy implementation of the same step."""
import numpy as np

from hmps import ParticleModel, slab
from hmps.dynamics.integrator import Stepper
from tests.reference.numpy_step import NumpyStep


def test_numba_and_numpy_steps_agree_to_round_off():
    model = ParticleModel.box((7e-3, 5e-3, 4e-3), 1e-3, 2.5)
    model.fix(slab(0, 0, 1e-3), "xz")
    model.add_force(slab(0, 6e-3, 7e-3), (3e3, -2e3, 1e3))
    s = Stepper(model, 5e-8, nu_mps=2.0)
    rng = np.random.default_rng(4)
    s.u[:] = 1e-5 * rng.standard_normal(s.u.shape) * model.mask  # finite strain: nonlinear terms on
    s.v[:] = 1e-1 * rng.standard_normal(s.v.shape) * model.mask
    ref = NumpyStep(model, nu_mps=2.0)
    u, v = s.u.copy(), s.v.copy()
    for _ in range(20):
        ref.step(u, v, s.dt)
    s.advance(20)
    assert np.abs(s.u - u).max() < 1e-12 * np.abs(u).max()
    assert np.abs(s.v - v).max() < 1e-10 * np.abs(v).max()
