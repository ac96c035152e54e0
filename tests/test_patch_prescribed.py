"""Patch tests with prescribed boundaries: an affine displacement u = G X prescribed on the
boundary is reproduced in the interior, with its F = I + G, its stress and zero residual,
to round-off (small strain 1e-3 and finite strain 0.1), by both solvers.

Reference: the exact solution itself (an affine field has a constant stress, so it is in
equilibrium with no body force, for the linear and the St. Venant–Kirchhoff law).  Both
discretizations reproduce affine fields exactly (HMPS: the least-squares gradient of eq. 5
is exact for affine fields; FEM: the element spaces contain them), so only round-off and
the solver tolerance are left: the tolerances below are a few hundred ulps of the
displacement scale and the Newton stopping tolerance.

HMPS needs the prescribed shell to be 2 re deep, not re: the force on particle i,
``sum_j w (Q_i + Q_j) r0_ij`` with ``Q_j = F_j S_j A_j^-1``, involves the shape matrices of
its neighbours, and a neighbour within re of the boundary has an incomplete neighbourhood
(A_j differs from the interior one), so the affine field is not the discrete equilibrium
of a particle next to such a neighbour (:func:`test_a_shell_of_depth_re_is_not_enough`).
"""
import numpy as np
import pytest

from continuum.material import STEEL, green_lagrange, svk_pk2
from continuum.regions import Region
from continuum.scene import Support
from fem_reference import build_model, internal_force, quadrature_stresses, solve_linear, solve_svk
from hmps import ParticleModel
from hmps.analysis.fields import stresses
from hmps.analysis.readout import region_monitor
from hmps.kernels.evaluate import displacement_gradients, internal_force as hmps_force
from hmps.static import solve_static

SIZE = (12e-3, 11e-3, 10e-3)
L0 = 1e-3


def gradient(strain: float) -> np.ndarray:
    """A general (non-symmetric) displacement gradient whose largest entry is ``strain``."""
    G = np.array([[0.9, 0.3, -0.2], [-0.4, 0.5, 0.25], [0.35, -0.15, -0.7]])
    return strain * G / np.abs(G).max()


def affine(G):
    return lambda X: X @ G.T


def boundary_shell(model, depth):
    """Particles within ``depth`` of a face: every particle whose neighbourhood is incomplete."""
    X = model.X0
    d = np.minimum(X, np.asarray(SIZE) - X).min(axis=1)
    return d < depth


@pytest.mark.parametrize("strain", [1e-3, 0.1])
@pytest.mark.parametrize("method", ["nk", "adr"])
def test_hmps_reproduces_a_prescribed_affine_field(strain, method):
    G = gradient(strain)
    model = ParticleModel.box(SIZE, L0, 2.1)
    shell = boundary_shell(model, 2 * 2.1 * L0)
    for i in np.flatnonzero(shell):  # hold the shell particle by particle at u = G X
        x = model.X0[i]
        model.fix(Region(tuple(x), tuple(x)), "xyz", value=affine(G))
    interior = ~shell
    assert interior.sum() >= 8
    mon = region_monitor(model, Region((4e-3,) * 3, (8e-3, 7e-3, 6e-3)), "x")
    opts = dict(tol_res=1e-10) if method == "nk" else dict(tol_res=1e-9, tol_u=1e-10)
    res = solve_static(model, mon, method, **({"load_steps": 2} if method == "nk" and strain > 0.01 else {}), **opts)
    exact = model.X0 @ G.T
    scale = strain * max(SIZE)
    assert np.abs(res.u - exact).max() < 1e-8 * scale
    H = displacement_gradients(model, res.u)
    assert np.abs(H - G).max() < 1e-7 * strain
    S = stresses(model, res.u)["pk2"]
    S_exact = svk_pk2(green_lagrange(G), STEEL.mu, STEEL.lam)
    assert np.abs(S[interior] - S_exact).max() < 1e-6 * np.abs(S_exact).max()
    f = hmps_force(model, res.u)
    assert np.abs(f[interior]).max() < 1e-8 * np.abs(S_exact).max() / L0


def test_a_shell_of_depth_re_is_not_enough():
    """With only the particles within re of the boundary prescribed, the exact affine field
    leaves an out-of-balance force on the free particles next to the shell of the order of
    the stress / l0 (the interior force scale): a consistency error of the method at
    incomplete neighbourhoods, not of the solver."""
    G = gradient(1e-3)
    model = ParticleModel.box(SIZE, L0, 2.1)
    u = model.X0 @ G.T
    S_exact = svk_pk2(green_lagrange(G), STEEL.mu, STEEL.lam)
    f = hmps_force(model, u)
    d = np.minimum(model.X0, np.asarray(SIZE) - model.X0).min(axis=1)
    deep = d >= 2 * 2.1 * L0
    next_to_shell = (d >= 2.1 * L0) & ~deep
    scale = np.abs(S_exact).max() / L0
    assert np.abs(f[deep]).max() < 1e-9 * scale
    assert np.abs(f[next_to_shell]).max() > 1e-2 * scale


def box_supports(G):
    """Every boundary face held at u = G X (six plane regions)."""
    out = []
    for axis in range(3):
        for v in (0.0, SIZE[axis]):
            lo = [-np.inf] * 3
            hi = [np.inf] * 3
            lo[axis] = hi[axis] = v
            out.append(Support(Region(tuple(lo), tuple(hi)), "xyz", affine(G)))
    return out


@pytest.mark.parametrize("element", ["hex1", "hex2", "hexs2"])
def test_fem_linear_reproduces_a_prescribed_affine_field(element):
    G = gradient(1e-3)
    model = build_model(SIZE, 2e-3, element, box_supports(G), [], STEEL)
    u = solve_linear(model).u
    exact = (model.basis.doflocs.T @ G.T).ravel()
    assert np.abs(u - exact).max() < 1e-10 * 1e-3 * max(SIZE)
    st = quadrature_stresses(model, u, "linear")
    eps = 0.5 * (G + G.T)
    sigma = 2 * STEEL.mu * eps + STEEL.lam * np.trace(eps) * np.eye(3)
    assert np.abs(st["cauchy"] - sigma).max() < 1e-8 * np.abs(sigma).max()


@pytest.mark.parametrize("element", ["hex1", "hex2"])
def test_fem_svk_reproduces_a_prescribed_affine_field_at_finite_strain(element):
    G = gradient(0.1)
    model = build_model(SIZE, 2e-3, element, box_supports(G), [], STEEL)
    res = solve_svk(model, n_steps=2)
    exact = (model.basis.doflocs.T @ G.T).ravel()
    assert np.abs(res.u - exact).max() < 1e-9 * 0.1 * max(SIZE)
    st = quadrature_stresses(model, res.u, "green")
    S_exact = svk_pk2(green_lagrange(G), STEEL.mu, STEEL.lam)
    assert np.abs(st["pk2"] - S_exact).max() < 1e-7 * np.abs(S_exact).max()
    r = internal_force(model, res.u)[model.free]
    assert np.abs(r).max() < 1e-7 * np.abs(S_exact).max() * 1e-6  # force ~ stress x area (mm^2)


def test_bad_prescribed_values_are_refused():
    model = ParticleModel.box(SIZE, L0, 2.1)
    with pytest.raises(Exception, match="support value"):
        Support(Region((0, 0, 0), (1e-3, 1, 1)), "x", (0.0, float("nan"), 0.0))
    with pytest.raises(Exception, match="shape"):
        model.fix(Region((0, 0, 0), (1e-3, 1, 1)), "x", value=lambda X: X[:, 0])
