"""Every scene builds on both solvers: its supports, loads and read-outs select material."""
import pathlib
import tomllib

import numpy as np
import pytest

from hmps import InputError
from studies.adapters import run_fem, run_hmps
from studies.scenes import SCENES, midspan_beam

COARSE = {"axial_bar": {"l0": 5e-3}, "shear_block": {"l0": 2.5e-3}, "cantilever": {"l0": 4e-3, "length": 0.04},
          "midspan_beam": {"l0": 4e-3, "span": 0.04}, "elastica_cantilever": {"l0": 4e-3, "length": 0.04},
          "bar": {"l0": 2.5e-3}, "shear": {"l0": 4e-3}, "beam": {"l0": 4e-3, "length": 0.04},
          "bimaterial_bar": {"l0": 4e-3, "ratio": 100.0},
          "file": {"l0": 4e-3, "content": tomllib.loads(
              (pathlib.Path(__file__).resolve().parents[1] / "examples" / "paper_cantilever_L004.toml").read_text())}}


@pytest.mark.parametrize("name", sorted(SCENES))
def test_scene_builds_for_particles_and_fem(name):
    scene = SCENES[name](**COARSE[name])
    model = run_hmps.build_model(scene)
    assert model.applied_force() == pytest.approx(sum(np.array(ld.force) for ld in scene.loads))
    assert (model.mask == 0).any()
    fem = run_fem.build_model(scene, h=scene.l0)
    assert fem.f_ext.reshape(-1, 3).sum(axis=0) == pytest.approx(model.applied_force())
    assert fem.fixed.size > 0


@pytest.mark.parametrize("supports", ["pin-pin", "pin-roller"])
def test_pins_are_mean_supports_of_the_end_slabs(supports):
    """A pin holds the mean displacement of its end slab (one constraint per held component,
    over every particle of the slab), on both solvers; no particle is held outright."""
    scene = midspan_beam(l0=4e-3, span=0.04, supports=supports)
    model = run_hmps.build_model(scene)
    assert (model.mask != 0).all()
    comps = sorted(c for _, c in model.mean_constraints)
    assert comps == ([0, 2, 2] if supports == "pin-roller" else [0, 0, 2, 2])
    slab = round(8e-3 / 4e-3) * 5 * 5  # the 8 mm slab: 2 layers of 5 x 5 particles
    assert all(idx.size == slab for idx, _ in model.mean_constraints)
    fem = run_fem.build_model(scene, h=scene.l0, element="hexs2")
    assert len(fem.constraints) == len(comps)
    for dofs, w in fem.constraints:
        assert w.sum() == pytest.approx(1.0)  # consistent weights (serendipity corners are negative)


def test_unknown_support_kind():
    with pytest.raises(InputError, match="^supports"):
        midspan_beam(supports="hinged")
