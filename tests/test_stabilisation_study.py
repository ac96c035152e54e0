"""verification_stabilisation in the default tier: the short cantilever (continuum_convergence's
beam L = 0.04 m) at l0 = 4 and 2 mm for E_a / E = 0, 0.01, 0.1 and Kondo et al.'s E_a = E
(2.869 here), against the Hex2 FEM of the same problem.

* The stabilisation adds an energy c sum w |z|^2 >= 0 (docs/method.md), so the stiffness grows with
  E_a; the load is spread over the end slab and the read-out is that slab's mean deflection, the
  work-conjugate displacement, i.e. the compliance f.u / P, which can only fall as the stiffness
  grows (linear range: the load here strains the beam by ~1e-9).  Asserted: the tip falls strictly
  with every larger E_a at both spacings.
* The penalty vanishes for affine motion and is O(l0^2) on smooth fields, so the stabilised method
  still converges to the continuum: for E_a <= 0.1 the FEM lies in the first-order bracket of the
  two spacings (widened by the FEM's GCI and the solver tolerance; test_continuum_convergence
  explains the bracket).  At Kondo's E_a the penalty's stiffening (O(E_a l0^2), opposite in sign
  to the free surfaces' O(l0) softness) takes a larger share at 4 mm, and the error falls more
  slowly than first order (measured 0.100 -> 0.054, local order 0.89): only its fall is asserted.
  Measured HMPS/FEM at 2 mm: 1.2095, 1.2055, 1.1948, 1.0543.
* The torsion bar (continuum_convergence's, 20 x 20 mm, twisted by a couple) at 3.33 and 2.5 mm (6
  and 8 particles across): the reports' claim that Kondo's E_a = E over-stiffens torsion while the
  paper's E_a = 0 is soft.  Torsion warps the section, a field far from affine, so the penalty's
  stiffening outweighs the free surfaces' softness: HMPS/FEM above 1 at E_a = 0 and below 1 at
  E_a = E at both spacings, the stabilised error falling with l0 (measured, full study: 1.389 / 1.234
  and 0.876 / 0.925; the FEM's GCI 4.5e-4, far inside these margins).
"""
import numpy as np
import pytest

from studies.adapters import run_fem, run_hmps
from studies.scenes import SCENES
from studies.verification import stabilisation as study
from studies.verification.sequences import first_order_bracket


def test_stabilisation_stiffens_monotonically_and_keeps_convergence_to_the_fem():
    s = study.cc.SEQUENCES["beam L=0.04"]
    scene = SCENES[s.scene](**s.args)
    ref = run_fem.reference(scene, s.fem_h)["tip"]
    tips = {l0: [run_hmps.solve(scene, l0, "nk", ea=ea, tol_res=1e-8)[0]["tip"] for ea in study.EAS]
            for l0 in (4e-3, 2e-3)}
    for l0, t in tips.items():
        assert np.all(np.diff(t) < 0), (l0, t)
    for k, ea in enumerate(study.EAS):
        coarse, fine = tips[4e-3][k], tips[2e-3][k]
        if ea <= 0.1:
            lo, hi = first_order_bracket(4e-3, 2e-3, coarse, fine)
            slack = ref["gci"] + 1e-6
            assert lo * (1 - slack) <= ref["value"] <= hi * (1 + slack), (ea, coarse, fine, ref["value"])
        assert abs(fine - ref["value"]) < abs(coarse - ref["value"]), (ea, coarse, fine)
    assert study.KONDO_EA == pytest.approx(2.869, abs=1e-3)


def test_kondo_stabilisation_over_stiffens_the_torsion_bar():
    s = study.cc.SEQUENCES["torsion"]
    scene = SCENES[s.scene](**s.args)
    ref = run_fem.reference(scene, s.fem_h)["twist"]
    ratio = {(l0, ea): run_hmps.solve(scene, l0, "nk", ea=ea, tol_res=1e-8)[0]["twist"] / ref["value"]
             for l0 in s.full[:2] for ea in (0.0, study.KONDO_EA)}
    coarse, fine = s.full[:2]
    for l0 in (coarse, fine):
        assert ratio[l0, 0.0] > 1 + ref["gci"] and ratio[l0, study.KONDO_EA] < 1 - ref["gci"], ratio
    assert abs(ratio[fine, study.KONDO_EA] - 1) < abs(ratio[coarse, study.KONDO_EA] - 1), ratio
