"""Every scene builds on both solvers: its supports, loads and read-outs select material."""
import numpy as np
import pytest

from hmps import InputError
from studies.adapters import run_fem, run_hmps
from studies.scenes import SCENES, midspan_beam

COARSE = {"axial_bar": {"l0": 5e-3}, "shear_block": {"l0": 2.5e-3}, "cantilever": {"l0": 4e-3, "length": 0.04},
          "midspan_beam": {"l0": 4e-3, "span": 0.04}, "elastica_cantilever": {"l0": 4e-3, "length": 0.04}}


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
def test_line_supports_hold_one_particle_row(supports):
    scene = midspan_beam(l0=4e-3, span=0.04, supports=supports)
    model = run_hmps.build_model(scene)
    held_x = (model.mask[:, 0] == 0).sum()
    assert held_x == (5 if supports == "pin-roller" else 10)  # 5 particles per row across the width


def test_unknown_support_kind():
    with pytest.raises(InputError, match="^supports"):
        midspan_beam(supports="hinged")


def test_fem_pin_supports_are_the_same_lines():
    """FEM holds exactly the nodes on the particle rows' centre lines (a line hinge)."""
    scene = midspan_beam(l0=4e-3, span=0.04, supports="pin-pin")
    fem = run_fem.build_model(scene, h=scene.l0, element="hexs2")
    nodes = np.unique(fem.fixed // 3)
    xyz = fem.basis.doflocs[:, nodes]
    lines = [(s.region.lo[0], s.region.lo[2]) for s in scene.supports]
    on_line = [np.isclose(xyz[0], x) & np.isclose(xyz[2], z) for x, z in lines]
    assert np.logical_or(*on_line).all() and all(m.sum() >= 3 for m in on_line)
