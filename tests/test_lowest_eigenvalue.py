"""The stability monitors report the tangent's LOWEST eigenvalue, not the one nearest zero.

* :func:`continuum.monitor.lowest_eigenvalue` on a dense pencil with known eigenvalues (a random
  congruence of a diagonal one), its counts from an independent LDL^T (``scipy.linalg.ldl``): the
  lowest when the eigenvalues nearest 0 hold every negative one, and through shifts below the
  spectrum when they do not; a count that never reaches 0 is refused.
* Both solvers' monitors (:class:`fem_reference.paths.FemStability`,
  :class:`hmps.analysis.tangent_monitor.HmpsStability`) on a fixed-free column of 20 x 10 mm
  section, at the states ``t lambda_1 u0`` (the linear solution scaled past its first critical
  loads; the tangent there has 0, 1 and 2 negative eigenvalues, as the dense reference counts):
  ``mu_min`` equals the lowest eigenvalue of a dense ``scipy.linalg.eigh`` of the same pencil
  (K_T(u), M) over the unloaded one's, with the negative count beside it; one state has its
  eigenvalue nearest zero POSITIVE and its lowest negative (where shift-invert about 0 alone, the
  monitors' former answer, is wrong in sign), and the same states with the search about 0 cut to
  one eigenvalue go through shifts below the spectrum and still give the lowest.

Tolerances.  FEM: ARPACK at tol 1e-8 on exact factor solves gives the shift-inverted Ritz value to
~1e-8 relative, so mu to 1e-8 (|mu| + |shift|/nu0); 1e-6 is asserted.  HMPS: ARPACK at tol 1e-6 with
inverses applied to a true relative residual of 1e-4 (``MONITOR_ACCEPT``) perturbs the shift-inverted
operator by ~1e-4 relative, so mu to ~1e-4 (|mu| + |shift|/nu0) <= 3e-4 |mu| here; 1e-3 relative is
asserted (the dense reference is exact to round-off; measured errors: FEM ~1e-9, HMPS ~1e-8; it was
1e-4 with the former accept of 1e-5).
"""
import dataclasses

import numpy as np
import pytest
import scipy.linalg as sl

from continuum.errors import NotConvergedError
from continuum.monitor import lowest_eigenvalue
from linear_algebra.threads import solver_threads

RNG = np.random.default_rng(7)


def _eigh(K, M):
    """Dense generalized eigenvalues on one BLAS thread (two threads beside the PARDISO/OpenMP pools of the
    solvers measured 15 s against 0.2 s for n = 1056 on the shared 2-core machine)."""
    with solver_threads(blas=1):
        return sl.eigh(K, M, eigvals_only=True)


def _pencil(w):
    """(K, M) with generalized eigenvalues ``w``: K = V^T diag(w) V, M = V^T V, V a random well-conditioned matrix."""
    n = len(w)
    V = np.eye(n) + 0.3 * RNG.standard_normal((n, n)) / np.sqrt(n)
    return V.T @ np.diag(w) @ V, V.T @ V


def _dense_solver(K, M, calls):
    def negatives(sigma):
        calls.append(sigma)
        _, D, _ = sl.ldl(K - sigma * M)
        return int(np.count_nonzero(np.linalg.eigvalsh(D) < 0))  # Sylvester: the inertia of K - sigma M

    def nearest(sigma, k):
        w, X = sl.eigh(K, M)
        i = np.argsort(np.abs(w - sigma))[:k]
        return w[i], X[:, i]
    return nearest, negatives


@pytest.mark.parametrize("w, shifts", [
    ([0.5, 1.0, 3.0, 9.0], 0),                 # definite: the nearest is the lowest, no shift
    ([-1.18, 1.17, 3.0, 9.0], 0),              # nearest zero +1.17, lowest -1.18: the c + 1 = 2 nearest hold it
    ([-50.0, -0.3, 0.1, 0.2, 5.0], 8),         # the 3 nearest miss -50: shifts -0.6, -1.2, ..., -76.8
])
def test_dense_pencil_lowest(w, shifts):
    K, M = _pencil(np.array(w))
    calls = []
    nu, phi, info = lowest_eigenvalue(*_dense_solver(K, M, calls))
    assert nu == pytest.approx(min(w), rel=1e-10)
    assert np.linalg.norm(K @ phi - nu * M @ phi) <= 1e-9 * np.linalg.norm(K) * np.linalg.norm(phi)
    assert info["negative"] == sum(x < 0 for x in w) and len(info["shifts"]) == shifts
    assert all(s < min(w) for s in info["shifts"][-1:])  # the last shift lies below the spectrum


def test_a_count_that_never_reaches_zero_is_refused():
    K, M = _pencil(np.array([-2.0, 0.5, 1.0]))
    nearest, _ = _dense_solver(K, M, [])
    with pytest.raises(NotConvergedError, match="below the tangent's spectrum"):
        lowest_eigenvalue(lambda s, k: nearest(s, 1), lambda s: 1)


# -- both solvers on a column past its first critical loads ------------------------------------

def _column(supports="fixed-free"):
    from studies.scenes.columns import column
    sc = column(length=0.2, supports=supports)
    return dataclasses.replace(sc, size=(sc.size[0], 0.02, 0.01))  # 20 x 10 mm: the weak axis buckles first


def _one_nearest(monkeypatch, module):
    """Cut the search about 0 to one eigenvalue: a state with a negative eigenvalue beyond the nearest
    positive one then needs the shifts below the spectrum."""
    def cut(nearest, negatives):
        return lowest_eigenvalue(lambda s, k: nearest(s, 1 if s == 0.0 else k), negatives)
    monkeypatch.setattr(module, "lowest_eigenvalue", cut)


def _check(states, reported, negatives, tol):
    """Each state's (dense eigenvalues / dense unloaded lowest) against the monitor's (mu, count)."""
    counts = []
    for w, mu, neg in zip(states, reported, negatives):
        counts.append(int(np.count_nonzero(w < 0)))
        assert mu == pytest.approx(w[0], rel=tol)
        assert neg >= counts[-1]
    return counts


@pytest.fixture(scope="module")
def fem_column():
    from fem_reference.buckling import critical_loads
    from studies.adapters import run_fem
    model = run_fem.build_model(_column(), 0.01, "hexs2", 1)
    return model, critical_loads(model, k=2)


FEM_T = (0.5, 1.5, 3.2, 5.0)  # measured critical factors 24.1, 95.4 (ratio 3.96): 0, 1, 1, 2 negative


@pytest.mark.parametrize("cut", [False, True])
def test_fem_monitor_reports_the_lowest(fem_column, monkeypatch, cut):
    import fem_reference.paths as paths
    model, res = fem_column
    if cut:
        _one_nearest(monkeypatch, paths)
    fp = paths.FemPath(model)
    st = paths.FemStability(fp)
    dense, mus, nearest = [], [], []
    try:
        w0 = None
        for t in (0.0,) + FEM_T:
            x = fp.reduce(t * res.factors[0] * res.u0)
            mu, _ = st.lowest(x)
            w = _eigh(fp.factor_at(x)[1].toarray(), st.M.toarray())
            w0 = w[0] if w0 is None else w0
            dense.append(w / w0)
            mus.append(mu)
            nearest.append(w[np.argmin(np.abs(w))] / w0)
    finally:
        st.release()
        fp.release()
    counts = _check(dense, mus, st.negative, 1e-6)
    assert counts == [0, 0, 1, 1, 2] and st.negative == counts  # the factor's inertia is exact here
    assert nearest[3] > 0 > mus[3]  # nearest zero positive, lowest negative: the case shift-invert about 0 misses
    assert (sum(st.shifts) > 0) == cut


@pytest.fixture(scope="module")
def hmps_column():
    from hmps.analysis.buckling import critical_loads
    from studies.adapters import run_hmps
    model = run_hmps.build_model(_column(), 0.005, 2.1)  # 352 particles, 4 x 2 across
    return model, critical_loads(model, k=3)


HMPS_T = (0.5, 5.0, 9.25)  # measured critical factors 6.47, 58.5, 61.1 (ratios 9.04, 9.44): 0, 1, 2 negative


def _hmps_dense(model, u):
    """The dense pencil's eigenvalues on the admissible space: the row assembly of the tangent
    (:func:`~hmps.static.tangent.assemble_tangent_by_rows`, not the pattern fill the factors use),
    checked against the matrix-free tangent the monitor's eigen-solves apply, on an orthonormal basis
    Z of the free DOFs with ``C x = 0`` (the mean constraints; the supports leave no rigid motion)."""
    from continuum.kinematics import free_rigid_modes
    from hmps.static.tangent import TangentOperator, assemble_tangent_by_rows
    free = np.flatnonzero(model.mask.ravel() > 0)
    K = assemble_tangent_by_rows(model, np.reshape(u, (model.n, 3)), model.ea).toarray()[np.ix_(free, free)]
    KT = TangentOperator(model, np.reshape(u, (model.n, 3)), ea=model.ea, diag_fixed=0.0)
    for _ in range(2):
        x = np.zeros(3 * model.n)
        x[free] = RNG.standard_normal(free.size)
        assert np.linalg.norm(KT(x)[free] - K @ x[free]) <= 1e-10 * np.linalg.norm(K @ x[free])
    M = np.repeat(model.density, 3)[free]
    if not model.mean_constraints:
        return _eigh(0.5 * (K + K.T), np.diag(M))
    C = model.constraint_matrix()
    assert free_rigid_modes(model.X0, model.mask.ravel() == 0, C).shape[1] == 0  # no gauge
    Z = sl.null_space(C[:, free])
    return _eigh(Z.T @ (0.5 * (K + K.T)) @ Z, Z.T @ (M[:, None] * Z))


def _hmps_monitor(model, states):
    """(mu_min per state, the monitor) of :class:`~hmps.analysis.tangent_monitor.HmpsStability` on the
    path's solves, made and run inside the path's thread policy as :func:`hmps.analysis.path.run_path`
    does (a PARDISO handle analysed under one MKL thread count and factorized under another crashed
    MKL here: measured, a segmentation fault in the Cholesky of a pinned column at 2 -> 1 threads)."""
    import hmps.analysis.tangent_monitor as tm
    from hmps.analysis.path import MONITOR_ACCEPT, HmpsPath
    from hmps.dynamics.integrator import kernel_threads
    with kernel_threads(model), solver_threads():
        hp = HmpsPath(model)
        st = tm.HmpsStability(model, lambda u, b: hp.solve(u, b[:, None], MONITOR_ACCEPT)[:, 0], hp.factor,
                              accept=MONITOR_ACCEPT)
        try:
            mus = [st.lowest(np.ravel(u))[0] for u in states]
        finally:
            st.release()
            hp.release()
    return mus, st


@pytest.mark.parametrize("cut", [False, True])
def test_hmps_monitor_reports_the_lowest(hmps_column, monkeypatch, cut):
    import hmps.analysis.tangent_monitor as tm
    model, res = hmps_column
    if cut:
        _one_nearest(monkeypatch, tm)
    states = [t * res.factors[0] * res.u0 for t in HMPS_T]
    mus, st = _hmps_monitor(model, states)
    w0 = _hmps_dense(model, np.zeros(3 * model.n))[0]
    dense = [_hmps_dense(model, u) / w0 for u in states]
    nearest = [w[np.argmin(np.abs(w))] for w in dense]
    counts = _check(dense, mus, st.negative, 1e-3)
    assert counts == [0, 1, 2]
    assert nearest[1] > 0 > mus[1]  # nearest zero positive, lowest negative
    assert (sum(st.shifts) > 0) == cut

