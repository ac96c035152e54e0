"""Lee's frame along its load path: both solvers' arc-length continuation passes the first limit
point, the FEM limit load against the beam models' value, and a stalled run refuses.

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
"""
import numpy as np
import pytest

from continuum.errors import NotConvergedError
from continuum.monitor import MU_TOL
from studies.adapters.tasks_lee import fem_lee, hmps_lee
from studies.buckling.lee_frame import BEAM_LIMIT, landmarks, path_frame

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


def test_hmps_arc_length_passes_the_limit_point():
    """A coarse HMPS frame (L = 0.15 m, l0 = 10 mm: two particles over the depth, 192 particles) is
    enough for the path following's behaviour, not for its accuracy (the study measures that);
    ~12 s (its tangent is indefinite at E_a = 0 with two particles over the depth, so MINRES runs
    on a kept factor, ~100 iterations a solve)."""
    res = hmps_lee({"length": 0.15, "load_at": 0.03}, l0=0.01, ds=0.003, until="limit")
    df = path_frame(res)
    _passes_limit(df)
    mu = df["mu_min"].to_numpy()
    assert mu[0] > MU_TOL and mu[-1] < -MU_TOL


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
