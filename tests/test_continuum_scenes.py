"""The continuum scenes are one problem at every spacing, and the paper's two FEM readings
of a layer select the same particles.

A scene of :mod:`studies.scenes.continuum` must give the same supports, loads and read-outs
at every spacing of its sequence (only ``l0`` and the derived particle set change), and every
region bound must be a whole number of cells, so that the particles of a region fill it
exactly; then the FEM reference of every spacing is one and the same model.
"""
import dataclasses

import numpy as np
import pytest

from studies.adapters import run_fem, run_hmps
from studies.scenes import axial_bar, cantilever, shear_block
from studies.scenes.continuum import bar, beam, shear
from studies.verification.continuum_convergence import SEQUENCES

FACTORIES = {"bar": bar, "shear": shear, "beam": beam}


def problem(scene):
    """Everything of a scene but its spacing."""
    return {f.name: getattr(scene, f.name) for f in dataclasses.fields(scene) if f.name != "l0"}


@pytest.mark.parametrize("name", sorted(SEQUENCES))
def test_scene_is_the_same_problem_at_every_spacing(name):
    scene, args, _, full, _, _ = SEQUENCES[name]
    problems = [problem(FACTORIES[scene](l0=l0, **args)) for l0 in full]
    assert all(p == problems[0] for p in problems[1:])


@pytest.mark.parametrize("name", sorted(SEQUENCES))
def test_every_region_bound_is_a_whole_number_of_cells(name):
    scene, args, _, full, _, _ = SEQUENCES[name]
    for l0 in full:
        sc = FACTORIES[scene](l0=l0, **args)
        regions = [s.region for s in sc.supports + sc.fem_supports] + [ld.region for ld in sc.loads]
        regions += [r.region for r in sc.readouts.values()]
        bounds = [v for r in regions for v in r.lo + r.hi if np.isfinite(v)] + list(sc.size)
        cells = np.asarray(bounds) / l0
        assert np.allclose(cells, np.round(cells), atol=1e-9), (l0, bounds)


def test_fem_reference_of_two_spacings_is_one_model():
    a = run_fem.build_model(beam(l0=4e-3, length=0.04), h=0.01, element="hex1")
    b = run_fem.build_model(beam(l0=1e-3, length=0.04), h=0.01, element="hex1")
    assert np.array_equal(a.fixed, b.fixed) and np.allclose(a.f_ext, b.f_ext)


@pytest.mark.parametrize("factory, args", [(axial_bar, {"l0": 2e-3}), (shear_block, {"l0": 2e-3}),
                                           (cantilever, {"l0": 4e-3, "length": 0.04})])
def test_both_fem_readings_of_a_layer_select_the_same_particles(factory, args):
    slabs = run_hmps.build_model(factory(**args))
    centres = run_hmps.build_model(factory(mapping="centres", **args))
    assert np.array_equal(slabs.mask, centres.mask)
    assert np.allclose(slabs.fext, centres.fext)


def test_centre_plane_reading_of_the_bar_is_the_papers_theory():
    """With the layers read as centre planes the FEM bar spans 39 l0 between the held plane and
    the loaded plane: its elongation is P (L - l0)/(E A), the paper's delta_e, up to the 3-D
    effect of the x-only hold (measured 0.6 % at l0 = 2 mm, Richardson GCI 1e-4)."""
    sc = axial_bar(l0=2e-3, mapping="centres")
    ref = run_fem.reference(sc, h=5e-3)
    assert ref["delta"]["value"] / sc.theory["delta"] == pytest.approx(1.0, abs=0.01)
