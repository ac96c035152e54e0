"""Post-buckling (study postbuckling): the imperfect fixed–free column past its critical load
follows the elastica in both solvers.

Reference: the inextensible elastica of the cantilever column (Timoshenko & Gere §2.7,
:func:`continuum.stability.elastica_column`) on the arm L_a = L - t/2.  Each solver is normalised by
its own critical load, so what is compared is the path's shape.  Tolerance 1 % (the issue's) at a
tip rotation of 30°; what separates a 3-D body from the elastica at this slenderness is of order
(t / L_a)^2 = 0.3 % (extension, shear and the section's depth) plus the imperfection's 1e-3 L offset,
which at 30° changes P/P_cr by less than 0.1 % (the elastica's P/P_cr is 1.017 there, far from the
bifurcation); the measured gaps are 0.43 % (FEM) and 0.42 % (HMPS at 3.33 mm).
"""
import pytest

from studies.adapters.tasks_paths import fem_postbuckling, hmps_postbuckling
from studies.buckling import postbuckling as study
from studies.settings import KONDO_EA

ARGS = study.ARGS


def _at_30(result) -> float:
    return study.at_angle(study.path_frame(result["path"]), 30.0)["P/P_cr / elastica"]


def test_fem_path_within_one_percent_of_the_elastica_at_30_degrees():
    res = fem_postbuckling("column", ARGS, h=0.01, steps=12)
    assert _at_30(res) == pytest.approx(1.0, abs=0.01)


@pytest.mark.parametrize("ea", [0.0, KONDO_EA], ids=["paper", "kondo"])
def test_hmps_path_within_one_percent_of_the_elastica_at_30_degrees(ea):
    """HMPS Newton–Krylov at 5 mm (4 particles across, the coarsest spacing the scene's bounds
    allow), the paper's method (E_a = 0) and Kondo's E_a = E: at E_a = 0 its own critical load is far
    below the FEM's (0.81 of it at 3.33 mm, postbuckling), but the path's shape is the elastica's
    either way."""
    res = hmps_postbuckling("column", ARGS, l0=5e-3, steps=12, ea=ea)
    assert _at_30(res) == pytest.approx(1.0, abs=0.01)
