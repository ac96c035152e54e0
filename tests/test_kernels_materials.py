"""Per-particle material: a body that joins a stiff and a soft part.

* the per-particle stabilization force is minus the gradient of its energy
  ``(1/2) sum_i c_i sum_j w |z_ij|^2`` (central differences: the energy is quadratic, so
  they are exact up to round-off);
* the internal force is minus the gradient of the total stored energy (per-particle SVK
  plus stabilization);
* the step kernel, the reference passes and the NumPy reference give the same force;
* a homogeneous body built from two boxes equals the single-box body, bit for bit;
* the consumers of the per-particle masses: kinetic energy, the modified energy of an
  undamped run, the eigenproblem ``K x = w^2 M x``, the stability estimate, the stresses.
"""
import numpy as np
import pytest
import scipy.linalg as sl

from continuum.body import Body, Box
from continuum.material import STEEL, Material, green_lagrange, svk_pk2
from hmps import ParticleModel, slab
from hmps.analysis.fields import stresses
from hmps.analysis.modes import eigenmodes, free_dofs, tangent_matrix
from hmps.dynamics.integrator import Stepper
from hmps.dynamics.limit import cfl_time_step, max_elastic_frequency_sq
from hmps.kernels import energy, passes, twopass
from hmps.kernels.evaluate import displacement_gradients, free_loads, internal_force
from tests.reference.numpy_step import NumpyStep

L0 = 1e-3
SOFT = Material(E=70e9, nu=0.33, rho=2700.0)


def two_materials(cells=(10, 6, 6), cut=5, re=2.1):
    """Steel for x < cut l0, aluminium beyond (the default material is steel)."""
    nx, ny, nz = cells
    body = Body((Box((0, 0, 0), (cut * L0, ny * L0, nz * L0)),
                 Box((cut * L0, 0, 0), (nx * L0, ny * L0, nz * L0), SOFT)), material=STEEL)
    return ParticleModel.from_body(body, L0, re)


def rel(a, b):
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


def test_from_body_stores_the_material_of_every_particle():
    m = two_materials()
    assert m.materials == (STEEL, SOFT) and not m.homogeneous
    soft = m.X0[:, 0] > 5 * L0
    assert np.array_equal(m.material_id, soft.astype(int))
    phys = m.physics(1.0, 0.1)
    for name, arr in (("mu", phys.mu), ("lam", phys.lam), ("rho", phys.rho)):
        assert arr.shape == (m.n,)
        assert np.all(arr[soft] == getattr(SOFT, name)) and np.all(arr[~soft] == getattr(STEEL, name))
    c = 0.1 / (m.lambda_L * m.n0)
    assert np.allclose(phys.stab_coef, c * np.where(soft, SOFT.E, STEEL.E), rtol=1e-15)
    assert np.isscalar(phys.viscous_coef)
    assert cfl_time_step(m) == pytest.approx(0.5 * L0 / max(STEEL.p_wave_speed, SOFT.p_wave_speed))
    lay = m.kernel_layout()
    near = np.abs(m.X0[:, 0] - 5 * L0) < 2 * L0  # a neighbour across the interface
    assert lay.interior.sum() == 8 and not lay.interior[near].any()


def stab_only(m, ea):
    """Physics with the elastic law switched off (mu = lam = 0): the stabilization alone."""
    p = m.physics(0.0, ea)
    z = np.zeros(m.n)
    return p._replace(mu=z, lam=z)


def test_per_particle_stabilization_force_is_minus_the_gradient_of_its_energy():
    m = two_materials()
    rng = np.random.default_rng(0)
    u = 1e-5 * rng.standard_normal((m.n, 3))
    phys = stab_only(m, 0.3)
    assert phys.stab_coef.min() < phys.stab_coef.max()
    n = m.n
    H, Q, f_csr = np.empty((n, 3, 3)), np.empty((n, 3, 3)), np.empty((n, 3))
    passes.stress_pass(m.geometry, phys, u, H, Q)
    passes.force_pass(m.geometry, phys, free_loads(n), 1.0, u, np.zeros_like(u), H, Q, f_csr)
    f_new = np.empty((n, 3))
    twopass.force(m.kernel_layout(), phys, free_loads(n), 1.0, u, np.zeros_like(u), np.empty((n, 3, 3)),
                  twopass.make_work(n), f_new)
    assert rel(f_new, f_csr) < 1e-13

    def W(x):
        return energy.stabilization_energy_density_sum(m.geometry, x, displacement_gradients(m, x), phys.stab_coef)

    # the homogeneous formula with each particle's own c, c_i sum_j w (z_ij - z_ji), is not
    # the gradient of this energy: the check below must tell the two apart
    ref = NumpyStep(m)
    z = lambda Hm: np.einsum("mab,mb->ma", Hm, ref.r0)  # noqa: E731
    du = u[ref.cols] - u[ref.rows]
    wrong = ref._sum_rows(ref.w[:, None] * phys.stab_coef[ref.rows, None]
                          * (2 * du - z(H[ref.rows]) - z(H[ref.cols])))
    h = 1e-6
    for seed in range(3):
        d = np.random.default_rng(10 + seed).standard_normal(u.shape)
        dW = (W(u + h * d) - W(u - h * d)) / (2 * h)
        assert -np.sum(f_csr * d) == pytest.approx(dW, rel=1e-8)
        assert abs(-np.sum(wrong * d) - dW) > 1e-3 * abs(dW)


def stored_energy(m, u, ea):
    H = displacement_gradients(m, u)
    p = m.physics(0.0, ea)
    W = energy.strain_energy_density_sum(H, p.mu, p.lam)
    if ea:
        W += energy.stabilization_energy_density_sum(m.geometry, u, H, p.stab_coef)
    return W * m.volume


@pytest.mark.parametrize("ea", [0.0, 0.5])
def test_two_material_internal_force_is_minus_the_gradient_of_the_stored_energy(ea):
    m = two_materials((8, 5, 5), cut=4)
    u = 2e-5 * np.random.default_rng(0).standard_normal((m.n, 3))  # strains ~2 %: nonlinear
    f = internal_force(m, u, ea=ea) * m.volume
    h = 1e-9
    for seed in range(2):
        d = np.random.default_rng(1 + seed).standard_normal(u.shape)
        dW = (stored_energy(m, u + h * d, ea) - stored_energy(m, u - h * d, ea)) / (2 * h)
        assert np.isclose(-np.sum(f * d), dW, rtol=1e-6)


@pytest.mark.parametrize("nu, ea", [(0.0, 0.0), (2.0, 0.1)])
def test_step_kernel_reference_passes_and_numpy_agree_on_two_materials(nu, ea):
    m = two_materials()
    m.fix(slab(0, 0, L0), "xz")
    m.add_force(slab(0, 9 * L0, 10 * L0), (3e3, -2e3, 1e3))
    m.set_stabilization(ea)
    rng = np.random.default_rng(2)
    u = 1e-5 * rng.standard_normal((m.n, 3))
    v = 1e-2 * rng.standard_normal((m.n, 3))
    phys, loads, n = m.physics(nu, ea), m.loads(), m.n
    H, Q, f_csr = np.empty((n, 3, 3)), np.empty((n, 3, 3)), np.empty((n, 3))
    passes.stress_pass(m.geometry, phys, u, H, Q)
    passes.force_pass(m.geometry, phys, loads, 1.0, u, v, H, Q, f_csr)
    f_new = np.empty((n, 3))
    twopass.force(m.kernel_layout(), phys, loads, 1.0, u, v, np.empty((n, 3, 3)), twopass.make_work(n), f_new)
    f_np = NumpyStep(m, nu, ea).force(u, v)
    assert rel(f_new, f_csr) < 1e-13
    assert rel(f_np, f_csr) < 1e-12
    # and one step: v += dt f / rho_i
    s = Stepper(m, 1e-8, nu_mps=nu)
    s.u[:], s.v[:] = u, v
    uu, vv = u.copy(), v.copy()
    NumpyStep(m, nu, ea).step(uu, vv, 1e-8)
    s.advance(1)
    assert rel(s.v, vv) < 1e-12 and rel(s.u, uu) < 1e-12


def test_two_box_homogeneous_body_equals_the_single_box_body():
    one = ParticleModel.box((10 * L0, 6 * L0, 6 * L0), L0, 2.1)
    body = Body((Box((0, 0, 0), (4 * L0, 6 * L0, 6 * L0), STEEL), Box((4 * L0, 0, 0), (10 * L0, 6 * L0, 6 * L0))))
    two = ParticleModel.from_body(body, L0, 2.1)
    assert two.homogeneous and two.material == STEEL
    for a, b in zip(one.geometry, two.geometry):
        assert np.array_equal(a, b)
    for a, b in zip(one.physics(1.0, 0.1), two.physics(1.0, 0.1)):
        assert np.array_equal(a, b)
    assert np.array_equal(one.kernel_layout().interior, two.kernel_layout().interior)
    runs = []
    for m in (one, two):
        m.fix(slab(0, 0, L0))
        m.add_force(slab(0, 9 * L0, 10 * L0), (0.0, 1e3, 0.0))
        m.set_stabilization(0.1)
        s = Stepper(m, cfl_time_step(m), nu_mps=1.0)
        s.advance(20)
        runs.append((s.u, s.v, s.energies()))
    assert np.array_equal(runs[0][0], runs[1][0]) and np.array_equal(runs[0][1], runs[1][1])
    assert runs[0][2] == runs[1][2]


def test_modified_energy_of_a_two_material_run_is_conserved():
    """Undamped linear run from noise: kinetic (rho_i) + strain + stabilization + shadow stays
    constant, which needs the kinetic energy and the update to use the same masses."""
    m = two_materials((12, 5, 5), cut=6)
    m.fix(slab(0, 0, L0))
    m.set_stabilization(0.1)
    s = Stepper(m, cfl_time_step(m))
    s.u[:] = 1e-10 * np.random.default_rng(0).standard_normal(s.u.shape) * m.mask
    totals = []
    for _ in range(10):
        s.advance(50)
        e = s.energies()
        totals.append(e["kinetic"] + e["strain"] + e["stabilization"] - e["load_work"] + e["shadow"])
    totals = np.array(totals)
    assert (totals.max() - totals.min()) < 1e-6 * totals.mean()


def test_eigenproblem_and_stability_estimate_use_the_particle_masses():
    m = two_materials((6, 4, 4), cut=3)
    m.fix(slab(0, 0, L0))
    free = free_dofs(m)
    K = tangent_matrix(m).toarray()[np.ix_(free, free)]
    M = np.repeat(m.density, 3)[free]
    ref = sl.eigh(K, np.diag(M), eigvals_only=True)
    w2, X = eigenmodes(m, k=6)
    assert np.allclose(w2, ref[:6], rtol=1e-9, atol=1e-9 * ref[-1])
    assert np.allclose(K @ X, (M[:, None] * X) * w2, rtol=0, atol=1e-8 * np.abs(K).max())
    assert max_elastic_frequency_sq(m, tol=1e-8) == pytest.approx(ref[-1], rel=1e-6)


def test_stresses_use_each_particles_law():
    m = two_materials((8, 5, 5), cut=4)
    G = 1e-3 * np.array([[1.0, 0.3, -0.2], [0.1, -0.5, 0.4], [0.2, 0.0, 0.7]])
    s = stresses(m, m.X0 @ G.T)  # affine: the least-squares F is exact everywhere
    E = green_lagrange(G)
    soft = m.material_id == 1
    assert np.allclose(s["pk2"][soft], svk_pk2(E, SOFT.mu, SOFT.lam), rtol=1e-9, atol=1e-9 * SOFT.E * 1e-3)
    assert np.allclose(s["pk2"][~soft], svk_pk2(E, STEEL.mu, STEEL.lam), rtol=1e-9, atol=1e-9 * STEEL.E * 1e-3)


def test_mean_constraint_holds_on_two_materials():
    """The unfused step projects the acceleration in the mass metric: with per-particle
    densities the mean displacement of the slab stays zero (a projection of the force in the
    Euclidean metric would let it drift)."""
    from continuum.scene import Support
    m = two_materials((10, 5, 5), cut=5)
    region = slab(0, 3 * L0, 7 * L0)  # across the interface: both densities in the mean
    m.apply_support(Support(region, "xyz", kind="mean"))
    m.add_force(slab(0, 9 * L0, 10 * L0), (0.0, 2e3, 1e3))
    s = Stepper(m, cfl_time_step(m), nu_mps=1.0)
    s.advance(100)
    idx = m.particles_in(region)
    assert np.abs(s.u[idx].mean(axis=0)).max() < 1e-12 * np.abs(s.u).max()
    assert np.abs(s.v[idx].mean(axis=0)).max() < 1e-12 * np.abs(s.v).max()


def test_step_kernel_refuses_a_stabilization_that_varies_within_a_material():
    m = two_materials()
    s = Stepper(m, 1e-8)
    with pytest.raises(ValueError, match="stab_coef"):
        from hmps.kernels.layout import check_uniform_per_label
        check_uniform_per_label(s.layout, np.linspace(0.0, 1.0, m.n), "stab_coef")
