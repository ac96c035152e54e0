"""Lee's frame along its load path: both solvers' arc-length continuation passes the first limit
point, the FEM limit load against the beam models' value, a stalled run refuses, and what the
dynamic load increment does at the limit point.

* Passing the limit point: the load factor rises, reaches an interior maximum and falls, and the
  tangent gets at least one more negative eigenvalue across the maximum (at a limit point of a symmetric
  tangent an eigenvalue crosses zero: ``K_T t = -lam' f`` with ``lam' = 0`` there).  FEM: the
  factor's inertia (exact count); HMPS: the monitor's lowest eigenvalue changes sign between
  the unloaded state and the first falling state.
* The FEM limit load of the frame itself (L = 1.2 m, HexS2 h = 10 mm) against P L^2 / EI = 18.5 of
  beam models, within 2 %: the continuum's rigid corner (d x d) shortens each member's flexible
  length by up to d/2, which raises a load of the 1/L^2 kind by up to (L / (L - d/2))^2 - 1 = 1.7 %;
  shear flexibility lowers it by ~ (E / kG)(d / L)^2 ~ 1e-3; the quadratic mesh's stiffness error
  (2 x 3 elements over the section) raises it by less than the 0.1 % the buckling columns measured
  at this mesh; the beam value itself is quoted to three digits.
* A run whose step budget ends before its stop criterion raises NotConvergedError with the steps,
  the arc length and the load factor reached.
* The dynamic load increment (DLI) at the limit point: below the limit load it settles on the
  arc-length path, past it it settles far off the path; a run that blows up is recorded as
  diverged with its diagnosis.
"""
import numpy as np
import pytest

from continuum.errors import NotConvergedError
from continuum.monitor import MU_TOL
from studies.adapters.tasks_lee import fem_lee, hmps_lee, hmps_lee_dli
from studies.buckling.lee_frame import BEAM_LIMIT, DLI_LOADS, landmarks, path_frame
from studies.settings import KONDO_EA

SMALL = {"length": 0.15, "load_at": 0.03}  # the quick study's frame: L/d = 7.5


def _passes_limit(df):
    load = df["load_factor"].to_numpy()
    k = int(np.argmax(load))
    assert 0 < k < len(load) - 1, "the load maximum must be an interior state"
    assert np.all(np.diff(load[:k + 1]) > 0) and load[-1] < load[k]
    return k


@pytest.fixture(scope="module")
def fem_short():
    return fem_lee(SMALL, h=0.01, element="hexs2", ds=0.009, until="limit")


def test_fem_arc_length_passes_the_limit_point(fem_short):
    df = path_frame(fem_short)
    k = _passes_limit(df)
    neg = df["negative"].to_numpy()
    # an eigenvalue crossed zero across the maximum (the out-of-plane mode's crossing, 0.8 % below the
    # limit on this frame at h = 10 mm, may fall in the same bracket: at least one more)
    assert neg[k + 1] >= neg[k - 1] + 1
    assert "limit load [N]" in landmarks(df)


@pytest.fixture(scope="module")
def hmps_coarse():
    """A coarse HMPS frame (L = 0.15 m, l0 = 10 mm: two particles over the depth, 192 particles) is
    enough for the path following's behaviour, not for its accuracy (the study measures that);
    ~20 s (its tangent is indefinite at E_a = 0 with two particles over the depth, so MINRES runs
    on a kept factor, ~100 iterations a solve)."""
    return hmps_lee(SMALL, l0=0.01, ds=0.003, until="limit")


def test_hmps_arc_length_passes_the_limit_point(hmps_coarse):
    df = path_frame(hmps_coarse)
    _passes_limit(df)
    mu = df["mu_min"].to_numpy()
    assert mu[0] > MU_TOL and mu[-1] < -MU_TOL


def test_dli_follows_the_path_below_the_limit_and_leaves_it_past_it(hmps_coarse):
    """The dynamic load increment of the same model (E_a = 0, l0 = 10 mm) ramped to 0.9 and 1.1
    times the arc-length limit load, ~5 s.  Below: it settles on the static path, its ``down``
    within 1 % of the path's at the same load (the DLI stops at a residual of 1e-4 of the
    reference force, which near 0.9 of the limit, where the tangent stiffness is about a tenth of
    the secant one, is ~1e-3 in the displacement; the path's states lie ds = 3 mm of arc apart and
    linear interpolation between them on the curving branch adds a few 1e-3).  Past the limit, load
    control cannot stay on the path: it settles far off it (the frame folds to hang from the far
    pin), more than 1.5 times the ``down`` at the limit."""
    df = path_frame(hmps_coarse)
    lm = landmarks(df)
    unit = hmps_coarse["theory"]["EI_over_L2"]
    k = int(np.argmax(df["P [N]"].to_numpy()))
    below = hmps_lee_dli(SMALL, 0.01, load=0.9 * lm["limit load [N]"] / unit)
    assert below["outcome"] == "settled"
    static = np.interp(below["peak"], df["P [N]"][:k + 1], df["down"][:k + 1])
    assert below["final"]["down"] == pytest.approx(static, rel=0.01)
    past = hmps_lee_dli(SMALL, 0.01, load=1.1 * lm["limit load [N]"] / unit)
    assert past["outcome"] == "settled"
    assert past["final"]["down"] > 1.5 * lm["down at limit [m]"]


def test_dli_that_blows_up_is_recorded_as_diverged():
    """The study's run of the paper's method (E_a = 0, l0 = 5 mm) just past its limit load
    (DLI_LOADS: 1.05 of it): a particle near the load slab inverts during the snap (measured, ~8
    s); the task records the outcome and the diagnosis, no settled state."""
    res = hmps_lee_dli(SMALL, 5e-3, load=DLI_LOADS[0.0][1])
    assert res["outcome"] == "diverged" and "inverted" in res["diagnosis"]
    assert "final" not in res and res["stopped_at"]["load"] == pytest.approx(res["peak"])


def test_stalled_arc_length_raises_with_statistics():
    with pytest.raises(NotConvergedError, match="steps without reaching") as err:
        fem_lee(SMALL, h=0.01, ds=0.009, until="limit", max_steps=2)
    assert err.value.stats["steps"] == 2 and err.value.stats["load_factor"] > 0
    assert err.value.stats["arc_length"] > 0


@pytest.mark.slow
def test_fem_limit_load_of_lee_frame_against_beam_models():
    res = fem_lee({"length": 1.2, "load_at": 0.24}, h=0.01, element="hexs2", ds=0.02, until="limit")
    df = path_frame(res)
    _passes_limit(df)
    ratio = landmarks(df)["limit load [N]"] / res["theory"]["EI_over_L2"] / BEAM_LIMIT
    assert ratio == pytest.approx(1.0, abs=0.02)


@pytest.mark.slow
def test_stabilised_hmps_limit_load_converges_to_the_fem():
    """The stabilised HMPS (Kondo's E_a = E) limit load of the small frame over the FEM's (HexS2 h =
    10 mm, which moves 0.33 % on the mesh of 5 mm, measured in the study: far below HMPS's errors here,
    ~40 % and ~10 %) at l0 = 10 and 5 mm (2 and 4 particles over the depth; ~80 s): over-stiff at
    both, and the error falls
    at an order of at least 1 (the bending-dominated continuum problems converge at observed orders
    1.1-2.1, continuum_convergence)."""
    fem = landmarks(path_frame(fem_lee(SMALL, h=0.01, element="hexs2", ds=0.003, until="limit")))["limit load [N]"]
    err = {}
    for l0 in (0.01, 0.005):
        lim = landmarks(path_frame(hmps_lee(SMALL, l0=l0, ea=KONDO_EA, ds=0.003, until="limit")))["limit load [N]"]
        err[l0] = lim / fem - 1.0
    assert err[0.01] > err[0.005] > 0.0
    assert np.log(err[0.01] / err[0.005]) / np.log(2.0) >= 1.0
