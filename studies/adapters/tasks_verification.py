"""Task functions of the code-verification studies: plain parameters in, a dict out.

* manufactured solutions (:mod:`studies.verification.mms`): :func:`fem_mms`, :func:`hmps_mms`
  and the helpers they share (:func:`body_force_vector`, :func:`fem_errors`, :func:`hmps_errors`);
* dynamics against closed forms (:mod:`studies.verification.dynamics`): :func:`bar_mode`,
  :func:`fem_bar_modes`, :func:`wave_pulse` and the frequency estimator
  (:func:`estimate_frequency`, :func:`mode_frequency_from_energy`);
* the operator's spectrum (:mod:`studies.verification.spectrum`): :func:`operator_spectrum`;
* invariance (:mod:`studies.verification.invariance`): :func:`cantilever_static`,
  :func:`block_dynamic`.

Every body of these studies is a box; the manufactured field and its body force are those
of :mod:`continuum.manufactured`.
"""
import contextlib
import dataclasses
import functools
import math
import time

import numba
import numpy as np
from skfem import CellBasis, LinearForm

import fem_reference as fem
from continuum import closed_form as cf
from continuum import manufactured as ms
from continuum.material import Material
from continuum.regions import Region, slab
from continuum.scene import Support
from fem_reference.modal import eigenfrequencies
from hmps.analysis.fields import stresses
from hmps.analysis.readout import region_monitor
from hmps.dynamics import integrator
from hmps.dynamics.integrator import Stepper
from hmps.kernels.evaluate import displacement_gradients
from hmps.setup.model import ParticleModel
from hmps.static import solve_static

INF = math.inf

# --- manufactured solutions -------------------------------------------------------------------

MMS_BOX = (1.2, 1.0, 0.8)
"""The box of the manufactured-solution studies [m]: edges in the ratio 6 : 5 : 4 (no symmetry
that could hide an error in one component), every spacing l0 = 0.2 m / k fits it exactly."""

MMS_UNIT = 0.2
"""[m]: every spacing of the studies is MMS_UNIT / k (k an integer), so meshes and lattices fit
the box exactly and the element (particle) size is the same along every edge."""

MMS_MATERIAL = dict(E=1e5, nu=0.3, rho=1000.0)


def mms_material() -> Material:
    return Material(**MMS_MATERIAL)


@functools.lru_cache(maxsize=None)
def mms_amplitude(strain: float, box=MMS_BOX) -> float:
    """Amplitude a of the manufactured field on ``box`` whose largest Green-Lagrange strain is
    ``strain`` (a few seconds: computed once per process)."""
    return ms.amplitude_for_strain(strain, tuple(box))


def _face_supports(value, box=MMS_BOX):
    """Every boundary face of ``box`` held at ``value(X)`` (six plane regions, all components)."""
    out = []
    for axis in range(3):
        for v in (0.0, box[axis]):
            lo, hi = [-INF] * 3, [INF] * 3
            lo[axis] = hi[axis] = v
            out.append(Support(Region(tuple(lo), tuple(hi)), "xyz", value))
    return out


def _fine_basis(model, extra: int = 2) -> CellBasis:
    """A basis of the model's element on its mesh with a quadrature ``extra`` orders above the
    model's (same dof numbering): for load vectors and error norms of non-polynomial fields."""
    spec = fem.ELEMENTS[model.element]
    return CellBasis(model.mesh, spec.factory(), intorder=spec.intorder + extra)


@LinearForm
def _density(v, w):
    return w["b"] * v


def body_force_vector(model, b, extra: int = 2) -> np.ndarray:
    """Consistent load vector (3 N,) of a body force density ``b(X) -> (n, 3)`` [N/m^3] with the
    model's basis: ``f[3 s + c] = Int b_c N_s dV``, Gauss rule ``extra`` orders above the model's."""
    basis = _fine_basis(model, extra)
    x = np.asarray(basis.global_coordinates())  # (3, ne, nq)
    bq = np.asarray(b(np.moveaxis(x, 0, -1)))  # (ne, nq, 3)
    f = np.zeros(3 * basis.N)
    for c in range(3):
        f[c::3] = _density.assemble(basis, b=bq[..., c])
    return f


def fem_errors(model, u, exact, exact_gradient, extra: int = 2) -> dict:
    """Relative errors of the displacement ``u`` (3 N,) and of its gradient against ``exact(X)`` and
    ``exact_gradient(X)``: L2 norms by a Gauss rule ``extra`` orders above the model's (relative to
    the L2 norm of the exact field); max norms over those quadrature points and the nodes
    (``u_max``) and over the nodes alone (``u_max_nodes``, where Lagrange elements are
    superconvergent), relative to the largest |exact| value."""
    basis = _fine_basis(model, extra)
    X = np.moveaxis(np.asarray(basis.global_coordinates()), 0, -1)  # (ne, nq, 3)
    uq = np.stack([np.asarray(basis.interpolate(u[c::3])) for c in range(3)], axis=-1)
    Hq = np.stack([np.moveaxis(basis.interpolate(u[c::3]).grad, 0, -1) for c in range(3)], axis=-2)
    ue, He = exact(X), exact_gradient(X)
    dx = basis.dx
    l2 = lambda e: float(np.sqrt(np.sum(dx * np.sum(e.reshape(dx.shape + (-1,)) ** 2, axis=-1))))  # noqa: E731
    nodes = model.basis.doflocs.T
    un = u.reshape(-1, 3)
    ux = exact(nodes)
    scale = max(float(np.abs(ux).max()), float(np.abs(ue).max()))
    node_err = float(np.abs(un - ux).max())
    return {"u_l2": l2(uq - ue) / l2(ue), "u_max": max(node_err, float(np.abs(uq - ue).max())) / scale,
            "u_max_nodes": node_err / scale, "H_l2": l2(Hq - He) / l2(He),
            "H_max": float(np.abs(Hq - He).max() / np.abs(He).max())}


def _plain(x):
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    return x


def fem_mms(element: str, k: int, strain: float, kind: str, n_steps: int = 1, box=MMS_BOX) -> dict:
    """FEM on MMS_BOX with element edge h = 0.2 m / k (6k x 5k x 4k elements): the exact
    displacement prescribed on every boundary node, the exact body force as a consistent load;
    ``kind`` "linear" (small-strain solve, the Navier body force) or "svk" (load-stepped Newton,
    ``n_steps`` increments, the SVK body force).  ``strain``: the largest Green-Lagrange strain
    of the field (its amplitude from :func:`continuum.manufactured.amplitude_for_strain`)."""
    mat = mms_material()
    L = tuple(box)
    a = mms_amplitude(strain, L)
    exact = lambda X: ms.displacement(X, a, L)  # noqa: E731
    grad = lambda X: ms.gradient(X, a, L)  # noqa: E731
    h = MMS_UNIT / k
    t0 = time.perf_counter()
    model = fem.build_model(L, h, element, _face_supports(exact, L), [], mat)
    if kind == "linear":
        model.f_ext = body_force_vector(model, lambda X: ms.linear_body_force(X, a, L, mat.mu, mat.lam))
        u = fem.solve_linear(model, rtol=1e-12).u
        solver = {}
    elif kind == "svk":
        model.f_ext = body_force_vector(model, lambda X: ms.body_force(X, a, L, mat.mu, mat.lam))
        res = fem.solve_svk(model, n_steps=n_steps, rtol=1e-10)
        u = res.u
        solver = {"newton_iterations": [s.iterations for s in res.steps],
                  "final_residual_ratio": res.steps[-1].residuals[-1] / max(res.steps[-1].residuals[0], 1e-300)}
    else:
        raise ValueError(f"kind must be 'linear' or 'svk', got {kind!r}")
    wall = time.perf_counter() - t0
    return _plain({"h": h, "amplitude": a, "n_dof": model.n_dof, "wall_time": wall, "solver": solver,
                   **fem_errors(model, u, exact, grad)})


SHELLS = {"2re": 2.0, "re": 1.0, "fixed": None}
"""Depth of the prescribed boundary shell in units of re: "2re" (every free particle's
neighbours have complete neighbourhoods: the consistent set-up, tests/test_patch_prescribed.py),
"re" (only the particles with incomplete neighbourhoods held: the documented comparison);
"fixed": every particle outside the box MMS_BOX shrunk by FIXED_SHELL on each side, the same
free region at every spacing (a whole number of layers, at least 2 re deep for k >= 4)."""

FIXED_SHELL = 0.2


def mms_particle_model(k: int, weight: str, ea: float, shell: str, strain: float, re_factor: float = 2.1,
                       box=MMS_BOX):
    """(model, free mask, amplitude): particles at l0 = 0.2 m / k on MMS_BOX, the exact displacement
    prescribed on every particle closer than ``SHELLS[shell] * re`` to a face, the exact SVK body
    force on the others."""
    mat = mms_material()
    L = tuple(box)
    a = mms_amplitude(strain, L)
    l0 = MMS_UNIT / k
    model = ParticleModel.box(L, l0, re_factor, mat, weight)
    depth = FIXED_SHELL * (1 - 1e-9) if shell == "fixed" else SHELLS[shell] * re_factor * l0
    layers = lambda d: math.ceil(d / l0 - 0.5)  # noqa: E731 - particle layers with centres closer than d
    if shell == "fixed" and layers(depth) < layers(2 * re_factor * l0):
        raise ValueError(f"the fixed shell ({FIXED_SHELL} m) holds fewer layers than a 2 re shell at l0 = {l0:g} m: "
                         "use k >= 4")
    exact = lambda X: ms.displacement(X, a, L)  # noqa: E731
    for axis in range(3):
        model.fix(slab(axis, 0.0, depth), "xyz", name=f"shell {'xyz'[axis]}-", value=exact)
        model.fix(slab(axis, L[axis] - depth, L[axis]), "xyz", name=f"shell {'xyz'[axis]}+", value=exact)
    free = model.mask[:, 0] == 1.0
    model.add_body_force(Region((-INF,) * 3, (INF,) * 3), lambda X: ms.body_force(X, a, L, mat.mu, mat.lam))
    model.set_stabilization(ea)
    return model, free, a


def hmps_errors(model, u, free, a, box=MMS_BOX) -> dict:
    """Relative errors over the free particles: displacement (RMS and max, against the RMS and the
    max of the exact field there), displacement gradient H = F - I and PK2 stress (RMS)."""
    mat = model.material
    L = tuple(box)
    X = model.X0[free]
    ue = ms.displacement(X, a, L)
    He = ms.gradient(X, a, L)
    Se = ms.pk2(X, a, L, mat.mu, mat.lam)
    H = displacement_gradients(model, u)[free]
    S = stresses(model, u)["pk2"][free]
    rms = lambda e: float(np.sqrt(np.mean(np.sum(e.reshape(len(X), -1) ** 2, axis=1))))  # noqa: E731
    du = u[free] - ue
    return {"u_l2": rms(du) / rms(ue), "u_max": float(np.abs(du).max() / np.abs(ue).max()),
            "H_l2": rms(H - He) / rms(He), "H_max": float(np.abs(H - He).max() / np.abs(He).max()),
            "S_l2": rms(S - Se) / rms(Se)}


def hmps_mms(weight: str, k: int, strain: float, ea: float = 0.0, shell: str = "2re", re_factor: float = 2.1,
             tol_res: float = 1e-10, load_steps: int = 1, check_tol: float = 0.0, threads: int = 1,
             box=MMS_BOX) -> dict:
    """HMPS (Newton-Krylov) on MMS_BOX at l0 = 0.2 m / k with the exact displacement prescribed on
    the boundary shell (:func:`mms_particle_model`) and the exact body force: errors of u, H and S
    over the free particles (:func:`hmps_errors`).  ``check_tol`` > 0 solves again to that tighter
    residual and reports how far the displacement moved (the solver's share of the error).
    ``threads``: Numba threads of the solve (1 by default: on a shared 2-core machine a parallel
    region waits for a descheduled thread, 144 s instead of 8.5 s measured at k = 4)."""
    with numba_threads(threads):
        model, free, a = mms_particle_model(k, weight, ea, shell, strain, re_factor, box)
        centre = np.asarray(box) / 2
        mon = region_monitor(model, Region(tuple(centre - 0.15), tuple(centre + 0.15)), "x")
        res = solve_static(model, mon, "nk", tol_res=tol_res, load_steps=load_steps)
        out = {"l0": model.l0, "amplitude": a, "particles": model.n, "free_particles": int(free.sum()),
               "wall_time": res.wall_time, "residual": res.residual, "newton_iterations": res.iterations,
               "krylov_iterations": res.steps, **hmps_errors(model, res.u, free, a, box)}
        if check_tol:
            tight = solve_static(model, mon, "nk", tol_res=check_tol, load_steps=load_steps)
            ue = ms.displacement(model.X0[free], a, tuple(box))
            rms = lambda e: float(np.sqrt(np.mean(np.sum(e ** 2, axis=1))))  # noqa: E731
            out["solver_change_l2"] = rms(tight.u[free] - res.u[free]) / rms(ue)
            out["check_tol"] = check_tol
    return _plain(out)


# --- frequency estimation ---------------------------------------------------------------------

def _poly_basis(tau, deg):
    return np.stack([tau ** p for p in range(deg + 1)], axis=1) if deg >= 0 else np.zeros((len(tau), 0))


def fft_peak_frequency(t, x, detrend: int = 1, pad: int = 8, fmin=None) -> float:
    """Frequency [1/unit of t] of the largest peak of the Hann-windowed, zero-padded spectrum of a
    uniformly sampled signal (polynomial ``detrend`` removed), interpolated by a parabola
    through the log magnitudes of the three bins around the peak (Gaussian interpolation)."""
    t, x = np.asarray(t, float), np.asarray(x, float)
    dt = np.diff(t)
    if not np.allclose(dt, dt.mean(), rtol=1e-6, atol=0):
        raise ValueError("fft_peak_frequency needs uniform sampling")
    tau = (t - t[0]) / (t[-1] - t[0]) * 2 - 1
    B = _poly_basis(tau, detrend)
    if B.shape[1]:
        x = x - B @ np.linalg.lstsq(B, x, rcond=None)[0]
    nfft = int(2 ** math.ceil(math.log2(len(x) * pad)))
    X = np.abs(np.fft.rfft(x * np.hanning(len(x)), nfft))
    f = np.fft.rfftfreq(nfft, float(dt.mean()))
    band = f >= (fmin if fmin is not None else 1.5 / (t[-1] - t[0]))  # skip the detrend's leftovers
    i = int(np.flatnonzero(band)[np.argmax(X[band])])
    delta = 0.0
    if 0 < i < len(X) - 1 and min(X[i - 1], X[i], X[i + 1]) > 0:
        a, b, c = np.log(X[i - 1]), np.log(X[i]), np.log(X[i + 1])
        den = a - 2 * b + c
        delta = 0.5 * (a - c) / den if den != 0 else 0.0
    return float((i + delta) * (f[1] - f[0]))


def _varpro(f, t, x, deg):
    tau = (t - t[0]) / (t[-1] - t[0]) * 2 - 1
    w = 2 * math.pi * f * (t - t[0])
    B = np.column_stack([_poly_basis(tau, deg), np.cos(w), np.sin(w)])
    coef, *_ = np.linalg.lstsq(B, x, rcond=None)
    r = x - B @ coef
    return float(r @ r), coef


def estimate_frequency(t, signal, detrend: int = 2, f0=None) -> float:
    """Frequency [1/unit of t] of the dominant oscillation of ``signal(t)``: starting from the FFT
    peak (or ``f0``), the f that minimises the least-squares residual of
    ``poly_detrend(t) + A cos(2 pi f t) + B sin(2 pi f t)`` (linear coefficients eliminated:
    variable projection), searched within one FFT bin 1/T of the start.  Exact (to 1e-7) on a
    noiseless sinusoid plus a quadratic drift from ~1.5 periods on."""
    from scipy.optimize import minimize_scalar

    t, x = np.asarray(t, float), np.asarray(signal, float)
    if t.ndim != 1 or t.shape != x.shape or len(t) < 8:
        raise ValueError("need 1-D t and signal of equal length >= 8")
    start = f0 if f0 is not None else fft_peak_frequency(t, x, detrend=min(detrend, 1))
    df = 1.0 / (t[-1] - t[0])
    res = minimize_scalar(lambda f: _varpro(f, t, x, detrend)[0], bounds=(max(start - df, 0.1 * start), start + df),
                          method="bounded", options={"xatol": 1e-12 * start})
    return float(res.x)


def mode_frequency_from_energy(t, energy, **kw) -> float:
    """Mode frequency from a kinetic (or strain) energy history: E(t) = E0 cos^2(2 pi f t)
    = E0/2 (1 + cos 4 pi f t) oscillates at 2 f, so this is half the estimated frequency."""
    return estimate_frequency(t, energy, **kw) / 2.0


# --- dynamics against closed forms ------------------------------------------------------------

BAR = dict(size=(0.5, 0.05, 0.05), E=1e5, nu=0.3, rho=1000.0)
"""The free-free bar of the bending-mode check: 0.5 x 0.05 x 0.05 m, E = 1e5 Pa, nu = 0.3,
rho = 1000 kg/m^3 (EI/(rho A L^4) = 1/3 s^-2: f_EB = 2.0558 Hz, a period of 0.486 s)."""


def bar_material() -> Material:
    return Material(BAR["E"], BAR["nu"], BAR["rho"])


@contextlib.contextmanager
def numba_threads(n: int):
    """Run the enclosed kernels on ``n`` Numba threads (at most the pool's size; restored afterwards)."""
    previous = numba.get_num_threads()
    numba.set_num_threads(max(1, min(int(n), numba.config.NUMBA_NUM_THREADS)))
    try:
        yield numba.get_num_threads()
    finally:
        numba.set_num_threads(previous)


def bar_closed_forms() -> dict:
    """Euler-Bernoulli and Timoshenko (Cowper's kappa) first free-free bending frequencies [Hz]."""
    L, b, h = BAR["size"]
    mat = bar_material()
    return {"euler_bernoulli": cf.euler_bernoulli_free_free(L, b, h, mat),
            "timoshenko": cf.timoshenko_free_free(L, b, h, mat),
            "timoshenko_shear_only": cf.timoshenko_free_free(L, b, h, mat, rotary_inertia=False)}


def bar_mode(l0: float, re_factor: float = 2.3, weight: str = "inverse_square", ea: float = 0.0,
             dt: float = 1e-4, periods: float = 3.0, velocity: float = 1e-4, sample_every: int = 10,
             threads: int = 1) -> dict:
    """Free vibration of the free-free BAR (particles at spacing l0) started with the velocity field
    of the Euler-Bernoulli first mode (v_z = V phi(x), v_x = -(z - h/2) V phi'(x): plane sections),
    run for ``periods`` periods of f_EB: the mode frequency from the kinetic-energy history
    (:func:`mode_frequency_from_energy`) and from the end-layer deflection, the estimator's
    spread over sub-windows, and the drift of the plain and the modified (shadow) total energy."""
    L, b, h = BAR["size"]
    mat = bar_material()
    ref = bar_closed_forms()
    with numba_threads(threads):
        model = ParticleModel.box(BAR["size"], l0, re_factor, mat, weight)
        model.set_stabilization(ea)
        end = region_monitor(model, slab(0, L - l0, L), "z")
        s = Stepper(model, dt, monitor=end)
        X = model.X0
        s.v[:, 2] = velocity * cf.free_free_mode_shape(X[:, 0], L)
        s.v[:, 0] = -(X[:, 2] - h / 2) * velocity * cf.free_free_mode_slope(X[:, 0], L)
        nsamples = int(math.ceil(periods / ref["euler_bernoulli"] / dt / sample_every))
        t = np.empty(nsamples + 1)
        energies = {k: np.empty(nsamples + 1) for k in ("kinetic", "strain", "stabilization", "shadow")}
        deflection = []

        def record(m):
            e = s.energies()
            t[m] = s.t
            for key in energies:
                energies[key][m] = e[key]

        record(0)
        t0 = time.perf_counter()
        for m in range(1, nsamples + 1):
            deflection.append(s.advance(sample_every))
            record(m)
        wall = time.perf_counter() - t0
    ke = energies["kinetic"]
    f_ke = mode_frequency_from_energy(t, ke)
    w = np.concatenate(deflection)
    tw = dt * np.arange(1, len(w) + 1)
    f_w = estimate_frequency(tw, w - w.mean(), detrend=1)
    # estimator spread: the same estimate on the first and the last 80 % of the record
    cut = int(0.2 * len(t))
    windows = [mode_frequency_from_energy(t[:-cut], ke[:-cut]), mode_frequency_from_energy(t[cut:], ke[cut:])]
    eig = None
    if model.n <= 5000:  # the assembled tangent's factorisation grows fast beyond
        with numba_threads(threads):
            eig = float(hmps_eigenfrequencies(model, 8)[6])
    plain = ke + energies["strain"] + energies["stabilization"]
    modified = plain + energies["shadow"]
    e0 = plain[0]
    return _plain({
        "particles": model.n, "l0": l0, "dt": dt, "steps": s.steps, "duration": s.t, "wall_time": wall,
        "frequency_ke": f_ke, "frequency_deflection": f_w, "frequency_windows": windows,
        "estimator_spread": max(abs(v - f_ke) for v in windows) / f_ke,
        "fft_frequency_ke": fft_peak_frequency(t, ke) / 2.0, "frequency_eigen": eig,
        "time_step_shift": (2 * math.pi * f_ke * dt) ** 2 / 24,
        "energy_drift_plain": float(np.abs(plain - e0).max() / e0),
        "energy_drift_modified": float(np.abs(modified - modified[0]).max() / e0),
        "energy_trend_modified": float((modified[-1] - modified[0]) / e0),
        "initial_energy": e0, **{f"f_{k}": v for k, v in ref.items()},
        "history": {"t": t[::2], "kinetic": ke[::2], "plain": plain[::2], "modified": modified[::2]},
    })


def hmps_eigenfrequencies(model, k: int = 10, ea: float | None = None) -> np.ndarray:
    """The k lowest eigenfrequencies [Hz] of the linearised HMPS model about u = 0, from its
    assembled tangent (:func:`hmps.static.tangent.assemble_tangent`, force per unit volume, so
    w^2 are the eigenvalues of K / rho), all DOFs free; shift-invert about a small negative
    shift (below the rigid modes of a free body)."""
    import scipy.sparse as sp
    from scipy.sparse.linalg import eigsh

    from hmps.static.tangent import assemble_tangent

    K = sp.csc_matrix(assemble_tangent(model, ea=ea)) / model.material.rho
    scale = float(np.abs(K.diagonal()).mean())
    w2 = eigsh(K, k=k, sigma=-1e-6 * scale, which="LM", return_eigenvectors=False)
    return np.sqrt(np.clip(np.sort(w2), 0.0, None)) / (2 * np.pi)


def fem_bar_modes(element: str = "hexs2", refine: int = 1, h: float = 0.025, k: int = 10) -> dict:
    """Lowest elastic eigenfrequencies [Hz] of the FEM free-free BAR (element edge h / refine).
    The body is free: the model is built with a point support (build_model needs one) which is
    then released; ``eigenfrequencies`` shifts below the six rigid modes, which are skipped."""
    mat = bar_material()
    corner = Support(Region((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
    t0 = time.perf_counter()
    model = fem.build_model(BAR["size"], h, element, [corner], [], mat, refine=refine)
    model = dataclasses.replace(model, fixed=np.zeros(0, dtype=np.int64), free=np.arange(model.n_dof),
                                u_fixed=np.zeros(model.n_dof))
    f = eigenfrequencies(model, k)
    rigid, elastic = f[:6], f[6:]
    return _plain({"h": h / refine, "n_dof": model.n_dof, "rigid": rigid, "frequency": elastic,
                   "first_bending": elastic[0], "wall_time": time.perf_counter() - t0})


WAVES = {
    # a longitudinal pulse in a slender bar with free lateral faces: bar speed sqrt(E / rho)
    "bar": dict(size=(2.0, 0.05, 0.05), sigma=0.1, x0=0.3, hold_lateral=False),
    # a plane P-wave: every particle's y and z held (uniaxial strain), sqrt((lam + 2 mu) / rho)
    "p": dict(size=(1.0, 0.1, 0.1), sigma=0.05, x0=0.2, hold_lateral=True),
}
"""The wave checks: body [m], Gaussian pulse width sigma [m] and start x0 [m].  Bar: sigma = 2
cross-section sides, so Love's lateral-inertia correction (group speed c0 (1 - 3 nu^2 k^2 r_p^2 / 2),
r_p^2 = (b^2 + h^2)/12) is below 0.6 % at the pulse's k = 1/sigma."""


def _peak_time(t, y):
    """Time of the maximum of a sampled signal, refined by a parabola through the three samples."""
    i = int(np.argmax(y))
    if 0 < i < len(y) - 1:
        a, b, c = y[i - 1], y[i], y[i + 1]
        den = a - 2 * b + c
        d = 0.5 * (a - c) / den if den != 0 else 0.0
        return float(t[i] + d * (t[1] - t[0]))
    return float(t[i])


def lattice_pulse(kind: str, l0: float, re_factor: float, weight: str, ea: float, t: np.ndarray,
                  amplitude: float = 1e-6) -> np.ndarray:
    """u_x (len(t), layers) of the same pulse on the infinite 1-D chain of particle layers whose
    dispersion is the HMPS symbol along [100] (:mod:`hmps.analysis.spectrum`):
    rho w(k)^2 = M Gam_x(k)^2 + c s(k), M = lam + 2 mu ("p": exact for the interior columns of
    the laterally held block) or E ("bar": the lattice's dispersion alone, without the
    lateral inertia of the bar or its surface layers).  Spectral solution on a periodic
    chain four body lengths long (the pulse never wraps)."""
    from hmps.analysis import spectrum as sx

    spec = WAVES[kind]
    mat = bar_material()
    L, sigma, x0 = spec["size"][0], spec["sigma"], spec["x0"]
    c = cf.bar_wave_speed(mat) if kind == "bar" else mat.p_wave_speed
    modulus = mat.E if kind == "bar" else mat.lam + 2 * mat.mu
    nlayers = int(round(L / l0))
    N = 4 * nlayers
    x = (np.arange(N) + 0.5) * l0
    xi = x - x0
    g = np.exp(-0.5 * (xi / sigma) ** 2)
    U = amplitude * sigma
    u0, v0 = U * g, c * U * xi / sigma ** 2 * g
    k = 2 * np.pi * np.fft.fftfreq(N, l0)
    kv = np.zeros((N, 3))
    kv[:, 0] = k
    gam, s1 = sx.symbol_parts(kv, re_factor, weight, l0)
    cstab = sx.stab_coefficient(re_factor, weight, ea, mat.E, l0) if ea else 0.0
    w = np.sqrt(np.clip(modulus * gam[:, 0] ** 2 + cstab * s1, 0, None) / mat.rho)
    U0, V0 = np.fft.fft(u0), np.fft.fft(v0)
    out = np.empty((len(t), nlayers))
    for m, tm in enumerate(t):
        sinc = np.where(w > 0, np.sin(w * tm) / np.where(w > 0, w, 1.0), tm)
        out[m] = np.fft.ifft(U0 * np.cos(w * tm) + V0 * sinc).real[:nlayers]
    return out


def wave_pulse(kind: str, l0: float = 0.01, re_factor: float = 2.3, weight: str = "inverse_square",
               ea: float = 0.0, dt: float = 1e-4, amplitude: float = 1e-6, sample_every: int = 2,
               threads: int = 1, width: float | None = None) -> dict:
    """A right-going Gaussian pulse u_x = U g(x - x0), v_x = -c U g'(x - x0) (g = exp(-s^2 / 2 sigma^2),
    c the continuum speed of ``kind``, :data:`WAVES`) in the BAR material: the arrival time of its
    peak (cross-section mean of u_x, parabolic refinement) at stations along the body and at
    the far end; the speed from a straight-line fit of arrival time against position over
    the interior stations (ends excluded by 3 sigma), and the far-end arrival against
    (L - x0) / c.  For "p" also the arrival on the central particle column.  ``width``
    replaces the cross-section's sides (smaller models for the tests)."""
    spec = WAVES[kind]
    mat = bar_material()
    size = spec["size"] if width is None else (spec["size"][0], width, width)
    L, sigma, x0 = size[0], spec["sigma"], spec["x0"]
    c = cf.bar_wave_speed(mat) if kind == "bar" else mat.p_wave_speed
    with numba_threads(threads):
        model = ParticleModel.box(size, l0, re_factor, mat, weight)
        model.set_stabilization(ea)
        if spec["hold_lateral"]:
            model.fix(Region((-INF,) * 3, (INF,) * 3), "yz", name="lateral")
        s = Stepper(model, dt)
        X = model.X0
        xi = X[:, 0] - x0
        g = np.exp(-0.5 * (xi / sigma) ** 2)
        U = amplitude * sigma
        s.u[:, 0] = U * g
        s.v[:, 0] = c * U * xi / sigma ** 2 * g
        layer = np.rint(X[:, 0] / l0 - 0.5).astype(int)
        nlayers = layer.max() + 1
        counts = np.bincount(layer, minlength=nlayers)
        yc, zc = size[1] / 2, size[2] / 2
        dist = np.hypot(X[:, 1] - yc, X[:, 2] - zc)
        column = dist <= dist.min() + 1e-9 * l0
        col_layer = layer[column]
        duration = 1.15 * (L - x0) / c
        nsamples = int(math.ceil(duration / dt / sample_every))
        t = np.empty(nsamples + 1)
        mean_ux = np.empty((nsamples + 1, nlayers))
        col_ux = np.empty((nsamples + 1, nlayers))

        def record(m):
            t[m] = s.t
            mean_ux[m] = np.bincount(layer, weights=s.u[:, 0], minlength=nlayers) / counts
            col = np.zeros(nlayers)
            np.add.at(col, col_layer, s.u[column, 0])
            col_ux[m] = col / np.bincount(col_layer, minlength=nlayers)

        record(0)
        e0 = s.energies()
        t0 = time.perf_counter()
        for m in range(1, nsamples + 1):
            s.advance(sample_every)
            record(m)
        wall = time.perf_counter() - t0
        e1 = s.energies()
    xs = (np.arange(nlayers) + 0.5) * l0
    interior = (xs > x0 + 3 * sigma) & (xs < L - 3 * sigma)
    arrivals = np.array([_peak_time(t, mean_ux[:, j]) for j in range(nlayers)])
    fit = np.polyfit(xs[interior], arrivals[interior], 1)
    pred = lattice_pulse(kind, l0, re_factor, weight, ea, t, amplitude)
    parr = np.array([_peak_time(t, pred[:, j]) for j in range(nlayers)])
    pfit = np.polyfit(xs[interior], parr[interior], 1)
    out = {"particles": model.n, "l0": l0, "speed_theory": c, "duration": s.t, "wall_time": wall,
           "speed_ratio_lattice": 1.0 / pfit[0] / c, "end_arrival_ratio_lattice": parr[-1] / ((xs[-1] - x0) / c),
           "speed_fit": 1.0 / fit[0], "speed_ratio": 1.0 / fit[0] / c,
           "end_arrival": arrivals[-1], "end_arrival_theory": (xs[-1] - x0) / c,
           "end_arrival_ratio": arrivals[-1] / ((xs[-1] - x0) / c),
           "fit_intercept": fit[1], "stations": xs[interior].tolist()[::5],
           "arrivals": arrivals[interior].tolist()[::5],
           "arrivals_lattice": parr[interior].tolist()[::5], "x0": x0}
    ecol = np.array([_peak_time(t, col_ux[:, j]) for j in range(nlayers)])
    fitc = np.polyfit(xs[interior], ecol[interior], 1)
    out.update(speed_ratio_column=1.0 / fitc[0] / c, end_arrival_ratio_column=ecol[-1] / ((xs[-1] - x0) / c))
    tot = lambda e: e["kinetic"] + e["strain"] + e["stabilization"] + e["shadow"]  # noqa: E731
    out["energy_change_modified"] = (tot(e1) - tot(e0)) / tot(e0)
    j_end = nlayers - 1
    out["end_history"] = {"t": t[::5].tolist(), "u": mean_ux[::5, j_end].tolist()}
    mid = int(np.argmin(np.abs(xs - (x0 + L) / 2)))
    out["mid_history"] = {"x": xs[mid], "u": mean_ux[::5, mid].tolist(), "lattice": pred[::5, mid].tolist()}
    return _plain(out)


# --- the operator's spectrum ------------------------------------------------------------------

SPECTRUM_EAS = (0.0, 0.01, 0.1, 1.0)
SOFT_THRESHOLDS = (1e-3, 1e-4)
DIRECTIONS = {"[100]": (1, 0, 0), "[110]": (1, 1, 0), "[111]": (1, 1, 1)}


def operator_spectrum(weight: str, re_factor: float, eas=SPECTRUM_EAS, n: int = 48, nu: float = 0.3) -> dict:
    """Spectrum statistics of the linearised HMPS operator (its Fourier symbol,
    :mod:`hmps.analysis.spectrum`) for one weight and re/l0, for each E_a in ``eas``: the
    fraction of the Brillouin zone (n^3 midpoints of an octant) whose lowest eigenvalue lies
    below 1e-3 / 1e-4 of the lowest branch's maximum ("branch_max") and of the overall maximum
    ("global_max"), the softest short wave (|k| l0 >= 0.5) against the maximum, the phase
    speeds at |k| l0 = 1e-3 and 0.5 against c_p and c_s along [100], [110], [111], and the
    Kondo conversion factors (:mod:`hmps.analysis.stabilization_convention`)."""
    from hmps.analysis import spectrum as sx
    from hmps.analysis import stabilization_convention as sc

    mat = Material(E=1.0, nu=nu, rho=1.0)
    cs, cp = math.sqrt(mat.mu / mat.rho), mat.p_wave_speed
    out = {"n": n, "zone_points": n ** 3, "soft": {}, "min_ratio": {}, "speeds": {}}
    zs = sx.zone_statistics(re_factor, weight, tuple(eas), SOFT_THRESHOLDS, n, nu)
    for d in ("branch_max", "global_max"):
        out["soft"][d] = {f"{ea:g}": {f"{t:g}": v for t, v in zs[d][ea].items()} for ea in eas}
    for ea in eas:
        key = f"{ea:g}"
        out["min_ratio"][key] = zs["min_ratio"][ea]
        out["speeds"][key] = {}
        for name, dvec in DIRECTIONS.items():
            row = {}
            for kl in (1e-3, 0.5):
                c = sx.long_wave_speeds(dvec, re_factor, weight, ea, mat, kl)
                row[f"{kl:g}"] = {"cs1": c[0] / cs, "cs2": c[1] / cs, "cp": c[2] / cp}
            out["speeds"][key][name] = row
    _, _, _, n0, lam_L = sx.neighbourhood(re_factor, weight)
    out["neighbours"] = int(len(sx.lattice_offsets(re_factor)))
    out["n0"], out["lambda_L"] = n0, lam_L
    out["kondo"] = {f"{form}_{norm}": sc.kondo_factor(re_factor, weight, norm, form)
                    for form in sc.FORMS for norm in sc.NORMALISERS}
    out["S_d"], out["S_c"] = sc.discrete_sum(re_factor, weight), sc.continuum_sum(re_factor, weight)
    return _plain(out)


# --- invariance -------------------------------------------------------------------------------

INVARIANCE_L0 = 1e-3


def _mirror_index(model) -> np.ndarray:
    """Particle j(i) at the mirror image (x, y, Lz - z) of particle i (same lattice)."""
    ijk = model.lattice.ijk
    nz = model.shape[2]
    index = {tuple(v): m for m, v in enumerate(ijk)}
    return np.array([index[(a, b, nz - 1 - c)] for a, b, c in ijk])


MIRROR = np.array([1.0, 1.0, -1.0])


def cantilever_static(threads: int = 1, mirrored: bool = False, tol_res: float = 1e-10, shape=(16, 4, 4),
                      ea: float = 0.1) -> dict:
    """A steel cantilever of ``shape`` particles (l0 = 1 mm, re = 2.1 l0, E_a = ``ea``: a well
    conditioned tangent, a few dozen Krylov iterations), two layers clamped at x = 0, a tip load
    (0, -F, F/2) on the upper half of the last layer (F = 20 N, out of every symmetry plane),
    solved by Newton-Krylov; ``mirrored``: the body mirrored in z (the load on the lower half,
    its z-component reversed).  Returns the displacement in the frame of the unmirrored body
    (mirrored back) so that answers compare entry by entry."""
    l0 = INVARIANCE_L0
    size = tuple(s * l0 for s in shape)
    with numba_threads(threads) as used:
        model = ParticleModel.box(size, l0, 2.1)
        model.set_stabilization(ea)
        model.fix(slab(0, 0, 2 * l0))
        zlo, zhi = (0.0, size[2] / 2) if mirrored else (size[2] / 2, size[2])
        fz = -10.0 if mirrored else 10.0
        model.add_force(Region((size[0] - l0, -INF, zlo), (INF, INF, zhi)), (0.0, -20.0, fz))
        tip = region_monitor(model, slab(0, size[0] - l0, size[0]), "y")
        res = solve_static(model, tip, "nk", tol_res=tol_res)
        u = res.u
        if mirrored:
            u = (u[_mirror_index(model)] * MIRROR)
    return _plain({"u": u, "readout": res.readout, "residual": res.residual, "iterations": res.iterations,
                   "krylov": res.steps, "threads_used": used, "particles": model.n, "pairs": model.pairs})


def block_dynamic(threads: int = 1, mirrored: bool = False, steps: int = 300, shape=(14, 12, 12),
                  ea: float = 0.1) -> dict:
    """Free vibration of a steel block of ``shape`` particles (l0 = 1 mm, re = 2.1 l0, first layer
    clamped, E_a = 0.1) from a seeded random velocity field (1e-3 m/s), ``steps`` symplectic-Euler
    steps at 0.5 x the CFL step l0/c: the final displacement (mirrored back for a body mirrored in
    z, the velocity field mirrored with it) and the energies.  14 x 12 x 12 particles have ~54k
    neighbour pairs, above the Stepper's threshold (PARALLEL_MIN_PAIRS) for using more than one
    thread; ``threads_used`` is what the kernels ran on."""
    l0 = INVARIANCE_L0
    size = tuple(s * l0 for s in shape)
    with numba_threads(threads) as used:
        model = ParticleModel.box(size, l0, 2.1)
        model.set_stabilization(ea)
        model.fix(slab(0, 0, l0))
        dt = 0.5 * l0 / model.material.p_wave_speed
        s = Stepper(model, dt)
        rng = np.random.default_rng(12)
        v = 1e-3 * rng.standard_normal((model.n, 3))  # indexed by the unmirrored body's particles
        v[model.mask == 0] = 0.0
        j = _mirror_index(model) if mirrored else np.arange(model.n)
        s.v[j] = v * (MIRROR if mirrored else 1.0)
        s.advance(steps)
        e = s.energies()
        u = s.u[j] * (MIRROR if mirrored else 1.0)
        if model.pairs < getattr(integrator, "PARALLEL_MIN_PAIRS", 0):
            used = 1
    return _plain({"u": u, "energies": e, "threads_used": used, "particles": model.n, "pairs": model.pairs,
                   "steps": steps, "dt": dt})
