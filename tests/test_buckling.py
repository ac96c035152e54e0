"""Linearised buckling in both solvers: the geometric stiffness and the critical loads.

* HMPS's K_sigma (:class:`hmps.analysis.buckling.GeometricStiffness`) against finite differences
  of the internal force: for SVK the force is a cubic polynomial of u, so the four-point mixed
  difference of ``f(eps u_bar + eta x)`` is exact up to round-off and equals minus the derivative
  of the tangent along u_bar, ``K_sigma(S(u_bar)) x + K_L(u_bar) x`` (the initial-displacement
  part K_L written out here from its formula);
* both solvers: the rigid-rotation identity of a prestress in equilibrium, ``K_sigma (W X) = W f``
  on the admissible space (W skew: the geometric stiffness of a body under dead loads resists an
  infinitesimal rotation only by the rotation of the load; exact for the discrete linear
  solution, so it checks K_sigma, the linear stress and their consistency together);
* FEM: the critical load of the slender pinned column within 1 % of the shear-corrected Euler load;
* HMPS: the Richardson limit of its critical load over three spacings within its GCI of the FEM's;
  at Kondo et al.'s E_a = E the error is an order of magnitude smaller and falls with l0 (the
  claim of buckling_columns' stabilised rows);
* a load without compression is refused naming the scene.
"""
import numpy as np
import pytest

from continuum.convergence import richardson
from continuum.errors import InputError
from continuum.material import STEEL
from continuum.scene import Load, Support
from fem_reference.buckling import GaugeFactor, free_motions, geometric_stiffness, linear_solution, reduced_pair
from fem_reference.linear import stiffness
from fem_reference.stress import quadrature_stresses
from hmps import ParticleModel, slab
from hmps.analysis.buckling import GeometricStiffness, critical_loads, linear_stress
from hmps.kernels import passes
from hmps.kernels.evaluate import displacement_gradients, free_loads, internal_force
from studies.adapters import run_fem, run_hmps
from studies.adapters.tasks_buckling import fem_buckling, hmps_buckling
from studies.scenes.columns import column
from studies.settings import KONDO_EA

L0 = 1e-3
SKEW = [np.array([[0, 0, 0], [0, 0, -1], [0, 1, 0]], float), np.array([[0, 0, 1], [0, 0, 0], [-1, 0, 0]], float),
        np.array([[0, -1, 0], [1, 0, 0], [0, 0, 0]], float)]


def _block(pinned=False):
    """A 10 x 4 x 4 block clamped at one end, or between two mean pins (x, y, z) with the load on a
    slab between them (the pins leave the rotation about x free: a gauge); supports closed under
    rotation, as the rotation identity needs."""
    m = ParticleModel.box((10 * L0, 4 * L0, 4 * L0), L0, 2.1, STEEL)
    if pinned:
        m.apply_support(Support(slab(0, 0, 2 * L0), "xyz", kind="mean"))
        m.apply_support(Support(slab(0, 8 * L0, 10 * L0), "xyz", kind="mean"))
        m.add_force(slab(0, 5 * L0, 7 * L0), (-3e3, 400.0, -200.0))
    else:
        m.fix(slab(0, 0, 2 * L0), "xyz")
        m.add_force(slab(0, 8 * L0, 10 * L0), (-3e3, 400.0, -200.0))
    return m


def _force_of(model, P):
    """Internal force per unit volume of a first Piola-Kirchhoff field P (n, 3, 3): -sum_i P_i G_im."""
    Q = np.ascontiguousarray(np.einsum("iab,ibc->iac", P, model.geometry.Ainv))
    out = np.empty((model.n, 3))
    z = np.zeros((model.n, 3))
    passes.force_pass(model.geometry, model.physics(0.0, 0.0), free_loads(model.n), 0.0, z, z,
                      np.zeros((model.n, 3, 3)), Q, out)
    return out


def _linear_pk2(model, H):
    eps = 0.5 * (H + np.swapaxes(H, 1, 2))
    return 2 * STEEL.mu * eps + STEEL.lam * np.trace(eps, axis1=1, axis2=2)[:, None, None] * np.eye(3)


def test_hmps_geometric_stiffness_against_finite_differences():
    m = _block()
    rng = np.random.default_rng(3)
    X = m.X0 / 0.01
    ubar = np.stack([X[:, 0] ** 2, np.sin(3 * X[:, 0]) * X[:, 2], X[:, 1] * X[:, 0]], axis=1) * 0.01
    ubar += 1e-3 * rng.standard_normal(ubar.shape) * 0.01
    x = rng.standard_normal((m.n, 3)) * 0.01
    eps = eta = 1e-3  # strains ~1e-3: the mixed term ~1e-6 of E, round-off ~1e-16 E -> 1e-10 relative
    f = lambda a, b: internal_force(m, a * ubar + b * x, ea=0.0)
    fd = (f(eps, eta) - f(eps, -eta) - f(-eps, eta) + f(-eps, -eta)) / (4 * eps * eta)  # = 2 B(ubar, x)
    Hb, Hx = displacement_gradients(m, ubar), displacement_gradients(m, x)
    K_L = -_force_of(m, np.einsum("iab,ibc->iac", Hb, _linear_pk2(m, Hx))
                     + _linear_pk2(m, np.einsum("iba,ibc->iac", Hb, Hx)))
    Ks = GeometricStiffness(m, linear_stress(m, ubar))(x).reshape(-1, 3)
    # d/d eps [K(eps ubar) x] = -2 B(ubar, x) = K_sigma x + K_L x
    assert np.abs(Ks + K_L + fd).max() <= 1e-8 * np.abs(Ks).max()
    # and K_sigma alone is the bigger part here, so the test sees it
    assert np.abs(Ks).max() > 0.1 * np.abs(fd).max()
    y = rng.standard_normal(3 * m.n)
    op = GeometricStiffness(m, linear_stress(m, ubar))
    assert abs(y @ op(x) - x.ravel() @ op(y)) <= 1e-12 * np.abs(y).max() * np.abs(op(x)).sum()


@pytest.mark.parametrize("pinned", [False, True])
def test_hmps_rotation_identity(pinned):
    from hmps.analysis.buckling import _Inverse, linear_solution as hmps_linear
    from hmps.static.preconditioners.direct import PardisoPreconditioner
    from hmps.static.tangent import TangentOperator
    from hmps.analysis.buckling import Admissible
    m = _block(pinned)
    P = Admissible(m)
    prec = PardisoPreconditioner(m, precision="double")
    try:
        K0 = TangentOperator(m, np.zeros((m.n, 3)), diag_fixed=0.0)
        u0 = hmps_linear(m, _Inverse(prec, K0, P, False, 1e-10), K0, P)
    finally:
        prec.release()
    Ks = GeometricStiffness(m, linear_stress(m, u0))
    for W in SKEW:
        lhs = P(Ks((m.X0 @ W.T).ravel()))
        rhs = P((m.fext @ W.T).ravel())
        assert np.abs(lhs - rhs).max() <= 1e-7 * np.abs(rhs).max()


@pytest.mark.parametrize("supports, axes", [("fixed-free", (0, 1, 2)), ("pinned-pinned", (0,))])
def test_fem_rotation_identity(supports, axes):
    """Rotations the supports are closed under (the top pin holds the mean of y and z only: the
    rotation about the axis)."""
    sc = column(0.1, supports)
    model = run_fem.build_model(sc, 0.01, "hexs2")
    K0r, _, T = reduced_pair(model, stiffness(model), None)
    from fem_reference.buckling import _order
    inv = GaugeFactor(K0r, free_motions(model, T), _order(model, T))
    try:
        u0 = linear_solution(model, inv, K0r, T)
    finally:
        inv.release()
    Ks = geometric_stiffness(model, quadrature_stresses(model, u0, "linear")["pk2"])
    X = model.basis.doflocs.T
    for W in (SKEW[a] for a in axes):
        lhs = (Ks @ (X @ W.T).ravel())[model.free]
        rhs = (model.f_ext.reshape(-1, 3) @ W.T).ravel()[model.free]
        if T is not None:
            lhs, rhs = T.T @ lhs, T.T @ rhs
        assert np.abs(lhs - rhs).max() <= 1e-7 * np.abs(model.f_ext).max()
    assert abs(Ks[3, 7] - Ks[7, 3]) <= 1e-12 * abs(Ks).max()


def test_fem_slender_pinned_column_against_engesser():
    """L/r = 139: the 3-D continuum between mean-slab pins is Euler's column to O((t/L)^2) ~ 1e-3;
    the 2-element-deep HexS2 mesh is within 3e-4 of its Richardson limit (0.2 m column, measured),
    so 1 % (the issue's tolerance) has room for both."""
    out = fem_buckling("column", {"length": 0.8, "supports": "pinned-pinned"}, h=0.01, refinements=(1,))
    P = out["meshes"][0]["factors"][0] * 1000.0
    assert P == pytest.approx(out["theory"]["P_engesser"], rel=0.01)
    assert out["meshes"][0]["factors"][1] == pytest.approx(out["meshes"][0]["factors"][0], rel=1e-6)  # y and z


def test_hmps_richardson_limit_within_its_gci_of_fem():
    """Fixed-free 0.2 m column at 4, 3.33, 2.5 mm (5, 6, 8 particles across): HMPS converges at
    order ~1.6; its Richardson limit must lie within its GCI of the FEM's limit (the FEM's own GCI,
    5e-4, is negligible beside it)."""
    args = {"length": 0.2, "supports": "fixed-free"}
    spacings = (4e-3, 20e-3 / 6, 2.5e-3)
    hm = [hmps_buckling("column", args, l0)["factors"][0] for l0 in spacings]
    fem = fem_buckling("column", args, h=0.01, refinements=(1, 2))["meshes"][-1]["factors"][0]
    fit = richardson(spacings, hm)
    assert 1.0 < fit.order < 2.5
    assert abs(fit.value - fem) <= fit.gci_fine * fit.value
    assert hm[0] < hm[1] < hm[2] < fem  # HMPS is softer than the continuum, and stiffens as l0 falls


def test_hmps_stabilised_column_error_is_ten_times_smaller_and_falls():
    """Fixed-free 0.2 m column at 4 and 3.33 mm: E_a = 0 is 20-27 % soft (the test above); at
    E_a = E the error must be below a tenth of E_a = 0's at both spacings (the report's claim that
    the stabilised method is the accurate one at 5-6 particles across) and must fall from 4 to
    3.33 mm (it converges); the FEM's GCI (5e-4) is far below both errors."""
    args = {"length": 0.2, "supports": "fixed-free"}
    spacings = (4e-3, 20e-3 / 6)
    fem = fem_buckling("column", args, h=0.01, refinements=(1, 2))["meshes"][-1]["factors"][0]
    err = {ea: [abs(hmps_buckling("column", args, l0, ea=ea)["factors"][0] / fem - 1) for l0 in spacings]
           for ea in (0.0, KONDO_EA)}
    assert all(s < 0.1 * p for s, p in zip(err[KONDO_EA], err[0.0])), err
    assert err[KONDO_EA][1] < err[KONDO_EA][0], err


def test_no_compression_is_refused_naming_the_scene():
    sc = column(0.1, "fixed-free")
    from dataclasses import replace
    tension = replace(sc, loads=(Load(sc.loads[0].region, (1000.0, 0.0, 0.0)),))
    model = run_hmps.build_model(tension, 4e-3)
    with pytest.raises(InputError, match="nothing in compression"):
        critical_loads(model, k=2)
    from studies.adapters import tasks_buckling
    with pytest.raises(InputError, match="scene column_fixed-free"):
        tasks_buckling._named(sc.name, lambda: critical_loads(model, k=2))
