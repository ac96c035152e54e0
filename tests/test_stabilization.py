"""The optional zero-energy-mode penalty on z_ij = r_ij - F_i r0_ij."""
import numpy as np

from hmps import ParticleModel
from hmps.kernels import energy as kernels
from hmps.kernels.evaluate import displacement_gradients, internal_force


def checkerboard(model):
    """u_x = (-1)^(ix+iy+iz): invisible to the least-squares F of an interior particle."""
    idx = np.rint(model.X0 / model.l0 - 0.5).astype(int).sum(axis=1)
    u = np.zeros((model.n, 3))
    u[:, 0] = 1e-9 * (-1.0) ** idx
    return u


def interior(model, layers=3):
    lo, hi = layers * model.l0, np.array(model.shape) * model.l0 - layers * model.l0
    return np.all((model.X0 > lo) & (model.X0 < hi), axis=1)


def test_checkerboard_is_a_zero_energy_mode_that_the_penalty_resists():
    model = ParticleModel.box((9e-3, 9e-3, 9e-3), 1e-3, 2.1)
    u = checkerboard(model)
    inner = interior(model)
    H = displacement_gradients(model, u)
    assert np.abs(H[inner]).max() < 1e-12 * 1e-9 / model.l0  # F sees no deformation at all
    f0 = internal_force(model, u)
    f1 = internal_force(model, u, ea=0.1)
    assert np.abs(f0[inner]).max() < 1e-12 * np.abs(f1[inner]).max()
    # the penalty force opposes the mode (restoring), and its energy is positive
    assert np.sum(f1[inner] * u[inner]) < 0
    stab = model.stabilization_coefficient(0.1)
    assert kernels.stabilization_energy_density_sum(model.geometry, u, H, stab) > 0


def test_penalty_vanishes_for_affine_motion_including_large_rotation():
    model = ParticleModel.box((6e-3, 5e-3, 4e-3), 1e-3, 2.1)
    c, s = np.cos(1.2), np.sin(1.2)
    F = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ np.diag([1.01, 0.99, 1.0])
    u = model.X0 @ (F - np.eye(3)).T
    H = displacement_gradients(model, u)
    stab = model.stabilization_coefficient(1.0)
    assert kernels.stabilization_energy_density_sum(model.geometry, u, H, stab) < 1e-20 * model.material.E
    assert np.allclose(internal_force(model, u, ea=1.0), internal_force(model, u, ea=0.0),
                       rtol=0, atol=1e-9 * np.abs(internal_force(model, u)).max())
