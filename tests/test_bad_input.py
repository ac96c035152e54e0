"""Bad input gets a clear error naming the parameter."""
import pytest

from hmps import InputError, Material, ParticleModel, slab, solve_dynamic
from hmps.readout import region_average

CUBE = (4e-3, 4e-3, 4e-3)


@pytest.mark.parametrize("kwargs,parameter", [
    (dict(nu=0.5), "nu"), (dict(nu=0.7), "nu"), (dict(E=0.0), "E"), (dict(E=-1.0), "E"),
    (dict(rho=0.0), "rho")])
def test_material_out_of_range(kwargs, parameter):
    with pytest.raises(InputError) as err:
        Material(**kwargs)
    assert err.value.parameter == parameter


@pytest.mark.parametrize("re_factor", [0.5, 1.0])
def test_influence_radius_not_above_spacing(re_factor):
    with pytest.raises(InputError, match="^re"):
        ParticleModel.box(CUBE, 1e-3, re_factor)


def test_body_one_layer_thick_has_singular_shape_matrix():
    with pytest.raises(InputError, match="^re: shape matrix"):
        ParticleModel.box((4e-3, 4e-3, 1e-3), 1e-3, 2.1)


def test_body_not_a_multiple_of_spacing():
    with pytest.raises(InputError, match=r"size\[1\]"):
        ParticleModel.box((4e-3, 4.5e-3, 4e-3), 1e-3, 2.1)


def test_unknown_weight():
    with pytest.raises(InputError, match="^weight"):
        ParticleModel.box(CUBE, 1e-3, 2.1, weight="gaussian")


def test_load_on_no_particles():
    model = ParticleModel.box(CUBE, 1e-3, 2.1)
    with pytest.raises(InputError, match="^tip load: box .* contains no particles"):
        model.add_force(slab(0, 5e-3, 6e-3), (1.0, 0, 0), name="tip load")


def test_static_solve_needs_a_load_and_a_known_method():
    model = ParticleModel.box(CUBE, 1e-3, 2.1)
    mon = region_average(model, slab(0, 3e-3, 4e-3), "x")
    with pytest.raises(InputError, match="^loads"):
        solve_dynamic(model, mon)
    model.add_force(slab(0, 3e-3, 4e-3), (1.0, 0, 0))
    with pytest.raises(InputError, match="^method"):
        solve_dynamic(model, mon, method="newton")
    with pytest.raises(InputError, match="^nu_mps"):
        solve_dynamic(model, mon, nu_mps=-1.0)
