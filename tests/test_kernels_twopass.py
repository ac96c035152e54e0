"""The two-pass step kernel (:mod:`hmps.kernels.twopass`, :func:`hmps.kernels.step.advance`)
against the kernel it replaced (``hmps/kernels`` at the commit :data:`benchmarks.pinned.STEP_KERNEL`,
checked out into a temporary folder by :mod:`benchmarks.pinned`; skipped where git cannot read it):
the force and H of random states, and 50 steps (chunked, with a read-out), on a box, a beam
and an L-shaped union of boxes, with and without viscosity and stabilization, with
prescribed displacements under a ramp and with mean-displacement constraints.  Homogeneous
bodies, so the baseline's scalar Physics applies; the agreement is round-off (the summation
order differs)."""
import numpy as np
import pytest

from benchmarks import pinned
from continuum.body import Body, Box
from continuum.scene import Support
from hmps import ParticleModel, slab
from hmps.dynamics.limit import cfl_time_step
from hmps.kernels import passes, step, twopass
from hmps.setup.layout import build_layout
from hmps.kernels.types import Monitor

L0 = 1e-3


@pytest.fixture(scope="module")
def old():
    """The pinned step kernel (stress pass, force pass, step loop; scalar physics)."""
    try:
        return pinned.step_kernels()
    except pinned.PinnedUnavailable as exc:
        pytest.skip(f"the pinned kernel is not available: {exc}")


def rel(a, b):
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


def loaded(m, cells_x):
    m.fix(slab(0, 0, L0), "xz")
    m.add_force(slab(0, (cells_x - 1) * L0, cells_x * L0), (3e3, -2e3, 1e3))
    return m


def box(cells):
    return loaded(ParticleModel.box(tuple(c * L0 for c in cells), L0, 2.1), cells[0])


def l_shape():
    """Two 6-cell-wide arms (an L): the x-fastest numbering has gaps, so index offsets vary."""
    body = Body((Box((0, 0, 0), (12 * L0, 6 * L0, 6 * L0)), Box((0, 0, 0), (6 * L0, 12 * L0, 6 * L0))))
    return loaded(ParticleModel.from_body(body, L0, 2.1), 12)


CASES = {"box 9x7x6": lambda: box((9, 7, 6)), "beam 24x6x5": lambda: box((24, 6, 5)), "L": l_shape}
PHYSICS = [(0.0, 0.0), (2.0, 0.0), (0.0, 0.1), (2.0, 0.1)]  # (nu_MPS, E_a / E)


def old_force(old, m, nu, ea, loads, scale, u, v):
    n = m.n
    H, Q, out = np.empty((n, 3, 3)), np.empty((n, 3, 3)), np.empty((n, 3))
    sp = pinned.scalar_physics(old, m, nu, ea)
    old.passes.stress_pass(m.geometry, sp, u, H, Q)
    old.passes.force_pass(m.geometry, sp, loads, scale, u, v, H, Q, out)
    return out, H


def new_force(m, nu, ea, loads, scale, u, v):
    n = m.n
    H, out = np.empty((n, 3, 3)), np.empty((n, 3))
    twopass.force(m.kernel_layout(), m.physics(nu, ea), loads, scale, u, v, H, twopass.make_work(n), out)
    return out, H


def csr_force(m, nu, ea, loads, scale, u, v):
    """The per-particle reference passes of hmps.kernels.passes."""
    n = m.n
    H, Q, out = np.empty((n, 3, 3)), np.empty((n, 3, 3)), np.empty((n, 3))
    phys = m.physics(nu, ea)
    passes.stress_pass(m.geometry, phys, u, H, Q)
    passes.force_pass(m.geometry, phys, loads, scale, u, v, H, Q, out)
    return out, H


@pytest.mark.parametrize("case", list(CASES))
def test_layout_uses_both_paths(case):
    m = CASES[case]()
    lay = m.kernel_layout()
    assert 0 < lay.interior.sum() < m.n and len(lay.bidx) == m.n - lay.interior.sum()
    cover = np.zeros(m.n, int)
    for i0, ln in zip(lay.tile_i0, lay.tile_len):
        cover[int(i0):int(i0 + ln)] += 1
    assert np.all(cover[lay.interior] == 1) and cover.max() == 1
    if case == "box 9x7x6":
        assert lay.interior.sum() == 5 * 3 * 2  # (n - 4) per axis at re = 2.1 l0
        assert len(lay.lap_off) == 16 and list(np.diff(lay.ax_ptr)) == [10, 10, 10]


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("strain", [1e-8, 1e-2])
@pytest.mark.parametrize("nu, ea", PHYSICS)
def test_force_equals_the_baseline_kernel(old, case, strain, nu, ea):
    m = CASES[case]()
    rng = np.random.default_rng(1)
    u = strain * L0 * rng.standard_normal((m.n, 3))
    v = 1e-2 * rng.standard_normal((m.n, 3))
    loads = m.loads()
    f_old, H_old = old_force(old, m, nu, ea, loads, 0.7, u, v)
    for impl in (new_force, csr_force):
        f, H = impl(m, nu, ea, loads, 0.7, u, v)
        assert rel(f, f_old) < 1e-13, impl.__name__
        assert rel(H, H_old) < 1e-13, impl.__name__


def test_a_body_without_interior_particles_takes_the_csr_path_only(old):
    m = box((6, 5, 4))
    lay = m.kernel_layout()
    assert lay.interior.sum() == 0 and len(lay.tile_i0) == 0 and len(lay.bidx) == m.n
    rng = np.random.default_rng(5)
    u = 1e-5 * rng.standard_normal((m.n, 3))
    v = 1e-2 * rng.standard_normal((m.n, 3))
    f_old, _ = old_force(old, m, 1.0, 0.1, m.loads(), 1.0, u, v)
    f_new, _ = new_force(m, 1.0, 0.1, m.loads(), 1.0, u, v)
    assert rel(f_new, f_old) < 1e-13


def test_labels_split_the_interior():
    """A particle whose neighbourhood holds another material label takes the CSR path."""
    m = box((12, 7, 7))
    label = (m.lattice.ijk[:, 0] >= 6).astype(np.int64)
    plain, split = build_layout(m.geometry, np.zeros(m.n, np.int64), L0), build_layout(m.geometry, label, L0)
    ix = m.lattice.ijk[:, 0]
    near = (ix >= 4) & (ix <= 7)  # within 2 cells of the interface x = 6 l0
    assert plain.interior[near].any() and not split.interior[near].any()
    assert np.array_equal(split.interior[~near], plain.interior[~near])


def run_both(old, m, nu, ea, ramp_steps, u0, v0, nsteps=50, chunks=(30, 20)):
    """(old u, v, H, history), (new u, v, H, history) after ``nsteps`` from (u0, v0)."""
    dt = cfl_time_step(m)
    loads = m.loads(ramp_steps * dt)
    rng = np.random.default_rng(3)
    idx = np.arange(0, m.n, 7, dtype=np.int64)
    mon = Monitor(idx, idx % 3, rng.standard_normal(idx.size))
    n = m.n
    uo, vo, Ho, ho = u0.copy(), v0.copy(), np.zeros((n, 3, 3)), np.zeros(nsteps)
    old.step.advance(m.geometry, pinned.scalar_physics(old, m, nu, ea), loads, uo, vo, Ho, np.zeros((n, 3, 3)),
                     np.zeros((n, 3)), 0.0, dt, nsteps, mon, ho)
    un, vn, Hn, hn = u0.copy(), v0.copy(), np.zeros((n, 3, 3)), np.zeros(nsteps)
    work = twopass.make_work(n)
    s0 = 0
    for k in chunks:  # in chunks, as a Stepper advances
        step.advance(m.kernel_layout(), m.physics(nu, ea), loads, un, vn, Hn, work, s0 * dt, dt, k, mon,
                     hn[s0:s0 + k])
        s0 += k
    return (uo, vo, Ho, ho), (un, vn, Hn, hn)


def assert_same_run(old, new, tol=1e-12):
    for a, b, name in zip(new, old, ("u", "v", "H", "history")):
        assert rel(a, b) < tol, name


@pytest.mark.parametrize("case", ["box 9x7x6", "L"])
@pytest.mark.parametrize("nu, ea, ramp", [(0.0, 0.0, 0.0), (5.0, 0.1, 20.0)])
def test_50_steps_equal_the_baseline_kernel(old, case, nu, ea, ramp):
    m = CASES[case]()
    rng = np.random.default_rng(3)
    u0 = 1e-6 * rng.standard_normal((m.n, 3)) * m.mask
    v0 = 1e-1 * rng.standard_normal((m.n, 3)) * m.mask
    before, new = run_both(old, m, nu, ea, ramp, u0, v0)
    assert_same_run(before, new)
    fixed = m.mask == 0
    assert np.all(new[0][fixed] == 0) and np.all(new[1][fixed] == 0)


def test_prescribed_displacements_under_a_ramp_equal_the_baseline_kernel(old):
    """Fixed DOFs at load_scale(t) u_fixed at the start of every step; their velocity stays."""
    m = ParticleModel.box((10 * L0, 7 * L0, 6 * L0), L0, 2.1)
    m.fix(slab(0, 0, L0))
    m.fix(slab(0, 9 * L0, 10 * L0), "xy", value=(2e-6, -1e-6, 0.0))
    assert m.prescribed
    u0 = m.initial_state(0.0)
    before, new = run_both(old, m, 1.0, 0.1, 80.0, u0, np.zeros_like(u0))
    assert_same_run(before, new)
    fixed = m.mask == 0
    scale49 = 49 / 80  # load factor at the start of the last step
    assert np.allclose(new[0][fixed], scale49 * m.u_fixed[fixed], rtol=1e-14, atol=0)
    assert np.all(new[1][fixed] == 0)
    assert np.any(new[0][m.mask > 0] != 0)


def test_mean_constraints_equal_the_baseline_kernel_and_hold(old):
    m = ParticleModel.box((10 * L0, 6 * L0, 6 * L0), L0, 2.1)
    region = slab(0, 4 * L0, 6 * L0)
    m.apply_support(Support(region, "xyz", kind="mean"))
    m.add_force(slab(0, 9 * L0, 10 * L0), (0.0, 2e3, -1e3))
    m.add_force(slab(0, 0, L0), (0.0, -2e3, 1e3))
    rng = np.random.default_rng(7)
    u0 = 1e-7 * rng.standard_normal((m.n, 3))
    u0 = m.project(u0)  # start on the constraint set
    before, new = run_both(old, m, 2.0, 0.1, 0.0, u0, np.zeros_like(u0))
    assert_same_run(before, new)
    idx = m.particles_in(region)
    assert np.abs(new[0][idx].mean(axis=0)).max() < 1e-12 * np.abs(new[0]).max()
    assert np.abs(new[1][idx].mean(axis=0)).max() < 1e-12 * np.abs(new[1]).max()
