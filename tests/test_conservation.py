"""Discrete conservation laws of the Hamiltonian particle system (eq. 9 is -dW/dr)."""
import numpy as np
import pytest

from hmps import ParticleModel, slab
from hmps.dynamics.integrator import Stepper
from hmps.kernels.evaluate import displacement_gradients, internal_force
from hmps.kernels import energy as kernels
from hmps.dynamics.limit import cfl_time_step


def random_field(model, amplitude, seed=0):
    return amplitude * np.random.default_rng(seed).standard_normal((model.n, 3))


def strain_energy(model, u, ea):
    """Total stored energy W(u) [J] including the stabilization penalty."""
    H = displacement_gradients(model, u)
    m = model.material
    W = kernels.strain_energy_density_sum(H, m.mu, m.lam)
    if ea:
        stab = model.stabilization_coefficient(ea)
        W += kernels.stabilization_energy_density_sum(model.geometry, u, H, stab)
    return W * model.volume


@pytest.mark.parametrize("ea", [0.0, 0.5])
def test_internal_force_is_minus_gradient_of_stored_energy(ea):
    model = ParticleModel.box((5e-3, 4e-3, 4e-3), 1e-3, 2.1)
    u = random_field(model, 2e-5)  # strains ~2 %: the nonlinear terms matter
    f = internal_force(model, u, ea=ea) * model.volume
    rng = np.random.default_rng(1)
    d = rng.standard_normal(u.shape)
    h = 1e-9
    dW = (strain_energy(model, u + h * d, ea) - strain_energy(model, u - h * d, ea)) / (2 * h)
    assert np.isclose(-np.sum(f * d), dW, rtol=1e-6)


@pytest.mark.parametrize("ea", [0.0, 0.5])
def test_internal_forces_conserve_linear_and_angular_momentum(ea):
    model = ParticleModel.box((6e-3, 5e-3, 4e-3), 1e-3, 2.5)
    u = random_field(model, 5e-5, seed=3)
    f = internal_force(model, u, ea=ea)
    scale = np.abs(f).sum()
    assert np.abs(f.sum(axis=0)).max() < 1e-12 * scale
    torque = np.cross(model.X0 + u, f).sum(axis=0)
    assert np.abs(torque).max() < 1e-12 * scale * 6e-3


def test_energy_of_undamped_free_vibration_is_conserved():
    """Symplectic Euler conserves its modified energy (kinetic + strain + the shadow term):
    over 5000 steps at C = 0.5 from a random start of strain ~1e-4, which excites the
    highest modes, the band stays below 1e-4 of the energy (measured: 2.2e-5; the
    residue is the geometric nonlinearity).  The plain kinetic + strain sum swings by
    ~8 %, which the second assertion checks so the test cannot pass vacuously."""
    model = ParticleModel.box((16e-3, 4e-3, 4e-3), 1e-3, 2.1)
    model.fix(slab(0, 0, 1e-3))
    s = Stepper(model, cfl_time_step(model))
    s.u[:] = random_field(model, 1e-7) * model.mask
    totals = []
    for _ in range(25):
        s.advance(200)
        e = s.energies()
        totals.append((e["kinetic"] + e["strain"] + e["shadow"], e["kinetic"] + e["strain"]))
    modified, plain = np.array(totals).T
    assert np.ptp(modified) < 1e-4 * modified.mean()
    assert np.ptp(plain) > 1e-2 * plain.mean()
