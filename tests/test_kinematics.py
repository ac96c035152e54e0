"""Affine deformations: the least-squares F of eq. (5) is exact, and the stress is the
closed-form SVK stress of that F everywhere, or zero for a rigid rotation."""
import numpy as np
import pytest

from hmps import ParticleModel, Material
from hmps.analysis.fields import stresses
from hmps.kernels.evaluate import displacement_gradients, internal_force

BLOCK = (6e-3, 5e-3, 4e-3)


def affine(model, F):
    return model.X0 @ (F - np.eye(3)).T


@pytest.mark.parametrize("re_factor,weight", [(2.1, "eq4"), (3.0, "eq4"), (2.5, "inverse_square")])
def test_affine_field_gives_exact_F_at_every_particle(re_factor, weight):
    model = ParticleModel.box(BLOCK, 1e-3, re_factor, weight=weight)
    F = np.array([[1.02, 0.01, -0.004], [0.003, 0.97, 0.02], [-0.01, 0.005, 1.03]])
    H = displacement_gradients(model, affine(model, F))
    assert np.abs(H - (F - np.eye(3))).max() < 1e-13


def test_stretch_and_shear_give_svk_stress_and_interior_equilibrium():
    mat = Material(E=210e9, nu=0.3)
    model = ParticleModel.box((10e-3, 10e-3, 10e-3), 1e-3, 2.1, material=mat)
    F = np.array([[1.01, 0.004, 0.0], [0.0, 0.995, 0.0], [0.0, 0.0, 1.0]])
    u = affine(model, F)
    E = 0.5 * (F.T @ F - np.eye(3))
    S_exact = 2 * mat.mu * E + mat.lam * np.trace(E) * np.eye(3)
    s = stresses(model, u)
    assert np.abs(s["pk2"] - S_exact).max() < 1e-9 * np.abs(S_exact).max()
    sigma_exact = F @ S_exact @ F.T / np.linalg.det(F)
    assert np.abs(s["cauchy"] - sigma_exact).max() < 1e-9 * np.abs(sigma_exact).max()
    # A uniform stress has no divergence.  Eq. (9) uses Q_j = P_j A_j^-1 of the neighbours,
    # so a particle feels no force only if its neighbours' neighbourhoods are full too:
    # 4 layers (2 x reach at re = 2.1 l0) from the surface.  Closer in, the truncated A_j
    # of surface particles leave a force of ~1 % of the surface value (an HMPS trait).
    f = internal_force(model, u)
    deep = np.all((model.X0 > 4e-3) & (model.X0 < 6e-3), axis=1)
    scale = np.abs(f).max()  # surface particles carry the traction
    assert deep.sum() == 8 and np.abs(f[deep]).max() < 1e-10 * scale


def test_rigid_rotation_of_90_degrees_is_stress_free():
    model = ParticleModel.box(BLOCK, 1e-3, 2.1)
    R = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # 90 deg about z
    u = affine(model, R)
    s = stresses(model, u)
    H = displacement_gradients(model, u)
    assert np.abs(H + np.eye(3) - R).max() < 1e-13
    assert np.abs(s["pk2"]).max() < 1e-12 * model.material.E
    assert np.abs(s["von_mises"]).max() < 1e-12 * model.material.E
    assert np.abs(internal_force(model, u)).max() < 1e-12 * model.material.E / model.l0
