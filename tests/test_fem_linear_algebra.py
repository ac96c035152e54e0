"""FEM linear algebra: the reduced block pattern and gather map, PARDISO with analysis reuse,
and agreement of the new direct path with the former SuperLU path (``method="superlu"``)."""
import gc
import warnings

import numpy as np
import pytest
import scipy.sparse as sp

from continuum.material import STEEL
from continuum.regions import Region
from continuum.scene import Load, Support
from fem_reference import build_model, solve_linear, solve_svk, stiffness
from fem_reference import solvers
from fem_reference.assembly import linear_element_chunks, linear_element_parts
from fem_reference.incompressible import sri_stiffness, solve_linear_sri
from fem_reference.linear import assemble_reduced, reduced_solver, reduced_system
from fem_reference.solvers import Pardiso, ReducedSolver, pardiso_available

INF = np.inf
L, H = 0.08, 0.02
TIP = Region((L, -INF, -INF), (L, INF, INF))
CLAMP = Support(Region((-INF, -INF, -INF), (0.0, INF, INF)))
needs_pardiso = pytest.mark.skipif(not pardiso_available(), reason="MKL PARDISO not available")


def _cantilever(element, P=1e3, h=0.01):
    return build_model((L, H, H), h, element, [CLAMP], [Load(TIP, (0, 0, -P), "face")], STEEL)


def _partial_model(element="hexs2"):
    """Supports that fix single components: nodes with fixed and free dofs (decoupled rows)."""
    sup = [Support(Region((0.013, -INF, -INF), (0.031, INF, INF)), (0,)),
           Support(Region((-INF, -INF, -INF), (INF, 0.0, INF)), (1,)),
           Support(Region((-INF, -INF, -INF), (INF, INF, 0.0)), (2,))]
    load = [Load(Region((0.04, -INF, -INF), (0.04, INF, INF)), (1e3, 2e2, -5e2), "face")]
    return build_model((0.04, 0.01, 0.012), 0.006, element, sup, load, STEEL)


def _rel(a, b):
    return np.linalg.norm(a - b) / np.linalg.norm(b)


@pytest.mark.parametrize("element", ["hex1", "hex2", "hexs2"])
def test_reduced_pattern_is_the_free_block(element):
    """The gathered upper blocks, mirrored, equal K[free][:, free] in the reduced order, and the
    decoupled rows of fixed components are diagonal."""
    model = _partial_model(element)
    p = model.reduced
    mat = model.material
    data = p.assemble_parts(linear_element_parts(model.G, model.dx, mat.mu, mat.lam), mat.lam, mat.mu)
    full = p.full(data)
    K = stiffness(model)
    Kff = K[model.free][:, model.free]
    r = p.rpos
    assert abs(full[r][:, r] - Kff).max() <= 1e-13 * abs(Kff).max()
    assert abs(full - full.T).max() == 0.0
    decoupled = np.setdiff1d(np.arange(p.n), r)
    assert decoupled.size > 0  # this scene has nodes with fixed and free components
    D = full[decoupled]
    assert np.all(D.getnnz(axis=1) == 1) and np.all(D[np.arange(decoupled.size), decoupled] > 0)
    # chunks of full element matrices give the same data as the fused parts
    from_chunks = p.assemble(linear_element_chunks(model.G, model.dx, mat.mu, mat.lam))
    assert np.abs(from_chunks - data).max() <= 1e-14 * np.abs(data).max()


def test_prescribed_coupling_at_element_level():
    """K_fp u_p from the elements that touch a prescribed value equals the full-matrix product."""
    G = np.array([[1.0, 0.3, -0.2], [0.1, -0.5, 0.4], [0.25, 0.2, 0.6]]) * 1e-3
    sup = [Support(Region((-INF,) * 3, (0.0, INF, INF)), "xyz", lambda X: X @ G.T),
           Support(Region((0.04, -INF, -INF), (INF, INF, INF)), (0, 2), (1e-5, 0.0, -2e-5))]
    model = build_model((0.04, 0.01, 0.012), 0.006, "hexs2", sup, [], STEEL)
    mat = model.material
    _, kfp = assemble_reduced(model, u_fixed=model.u_fixed,
                              parts=linear_element_parts(model.G, model.dx, mat.mu, mat.lam))
    K = stiffness(model)
    _, b = reduced_system(model, K, np.zeros(model.n_dof), model.u_fixed)
    assert _rel(kfp, -b) < 1e-13


@needs_pardiso
@pytest.mark.parametrize("element", ["hex2", "hexs2"])
def test_direct_agrees_with_superlu_linear(element):
    model = _cantilever(element)
    new = solve_linear(model)
    old = solve_linear(model, method="superlu")
    assert new.solve_info.backend == "pardiso" and old.solve_info.backend == "superlu"
    assert _rel(new.u, old.u) < 1e-10


@needs_pardiso
@pytest.mark.parametrize("element", ["hex2", "hexs2"])
def test_direct_agrees_with_superlu_svk(element):
    model = _cantilever(element, P=2e5)  # tip deflection ~ 5 % of L: clearly nonlinear
    new = solve_svk(model, n_steps=2)
    old = solve_svk(model, n_steps=2, method="superlu")
    assert [s.iterations for s in new.steps] == [s.iterations for s in old.steps]
    assert _rel(new.u, old.u) < 1e-10
    for a, b in zip(new.steps, old.steps):
        assert a.residuals[-1] <= 1e-8 * np.linalg.norm(a.load_factor * model.f_ext[model.free])


@needs_pardiso
def test_analysis_is_done_once_per_model():
    model = _cantilever("hexs2", P=2e5)
    before = Pardiso.analyses
    res = solve_svk(model, n_steps=3)
    its = sum(s.iterations for s in res.steps)
    solver = reduced_solver(model)
    assert Pardiso.analyses - before == 1 == solver.stats["analyses"] == res.timings["analyses"]
    assert solver.stats["factorizations"] == its == res.timings["factorizations"]
    solve_linear(model)  # the linear solve of the same model reuses the analysis
    solve_svk(model, n_steps=1)
    assert Pardiso.analyses - before == 1 and solver.stats["analyses"] == 1
    assert set(res.timings) >= {"assembly", "analysis", "factorization", "solve", "residual"}


@needs_pardiso
def test_indefinite_matrix_switches_to_symmetric_indefinite():
    model = _cantilever("hex1", h=0.005)
    p = model.reduced
    mat = model.material
    data = p.assemble_parts(linear_element_parts(model.G, model.dx, mat.mu, mat.lam), mat.lam, mat.mu)
    data[p.diag_blocks[::2]] *= -1.0  # negative diagonal entries: not positive definite
    solver = ReducedSolver(p, "direct")
    solver.factorize(data)
    assert solver._pardiso.mtype[0] == -2 and solver.stats["analyses"] == 2
    b = np.random.default_rng(1).standard_normal(p.n_free)
    x, info = solver.solve(b)
    A = p.full(data)[p.rpos][:, p.rpos]
    assert info.residual <= 1e-8 and _rel(A @ x, b) <= 1e-8


@needs_pardiso
def test_pardiso_memory_is_released():
    model = _cantilever("hexs2")
    solve_linear(model)
    handle = reduced_solver(model)._pardiso
    assert handle.analysed and not handle.factorized  # the factor is freed after the solve
    finalizer = handle._finalizer
    assert finalizer.alive
    del model, handle
    gc.collect()
    assert not finalizer.alive  # the model went away: phase -1 ran


def test_superlu_fallback_without_mkl(monkeypatch):
    model = _cantilever("hexs2")
    ref = solve_linear(model, method="superlu").u
    monkeypatch.setitem(solvers._MKL, "lib", None)
    monkeypatch.setitem(solvers._MKL, "error", "ImportError: test")
    monkeypatch.setattr(solvers, "_FALLBACK_WARNED", [])
    fresh = _cantilever("hexs2")
    with pytest.warns(RuntimeWarning, match="falls back to SciPy SuperLU"):
        res = solve_linear(fresh)
    assert res.solve_info.backend == "superlu" and _rel(res.u, ref) < 1e-10


def test_amg_hierarchy_is_reused_across_newton_iterations():
    model = _cantilever("hex1", P=2e5, h=0.005)
    res = solve_svk(model, n_steps=2, method="amg")
    solver = reduced_solver(model, "amg")
    assert solver.stats["amg_setups"] < solver.stats["factorizations"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = solve_svk(_cantilever("hex1", P=2e5, h=0.005), n_steps=2, method="superlu")
    assert _rel(res.u, ref.u) < 1e-6


def test_thread_policy(monkeypatch):
    monkeypatch.setenv(solvers.THREADS_ENV, "1")
    assert solvers.solver_threads(10 ** 6) == 1
    monkeypatch.setenv(solvers.THREADS_ENV, "3")
    assert solvers.solver_threads(10 ** 6) == 3
    assert solvers.solver_threads(100) == 1  # small systems always run on one thread
    monkeypatch.delenv(solvers.THREADS_ENV)
    assert solvers.solver_threads(10 ** 6) >= 1


def test_sri_solve_agrees_with_full_matrix_route():
    model = _cantilever("hex2")
    u = solve_linear_sri(model)
    A, b = reduced_system(model, sri_stiffness(model), model.f_ext)
    x = sp.linalg.spsolve(A.tocsc(), b)
    assert _rel(u[model.free], x) < 1e-10


def test_blas_is_single_threaded_inside_fem_solves_only():
    threadpoolctl = pytest.importorskip("threadpoolctl")
    ctl = threadpoolctl.ThreadpoolController().select(internal_api="openblas")
    if not ctl.lib_controllers:
        pytest.skip("no OpenBLAS loaded")
    before = [c.num_threads for c in ctl.lib_controllers]
    with solvers.single_threaded_blas():
        inside = [c["num_threads"] for c in threadpoolctl.ThreadpoolController().select(internal_api="openblas").info()]
    after = [c["num_threads"] for c in threadpoolctl.ThreadpoolController().select(internal_api="openblas").info()]
    assert all(n == 1 for n in inside) and after == before
