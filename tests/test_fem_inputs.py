"""Bad input raises InputError naming the parameter; regions map onto the mesh exactly."""
import numpy as np
import pytest

from continuum.regions import Region
from continuum.scene import Load, Support
from fem_reference import box_mesh, build_model, probe, region_mean, solve_linear
from fem_reference.mesh import check_aligned, elements_in
from continuum.errors import InputError, NotConvergedError
from continuum.material import STEEL

INF = np.inf
SIZE = (0.04, 0.01, 0.01)
CLAMP = Support(Region((-INF, -INF, -INF), (0.004, INF, INF)))
END = Region((0.039, -INF, -INF), (INF, INF, INF))


def test_unknown_element():
    with pytest.raises(InputError, match="element"):
        build_model(SIZE, 0.005, "hex27", [CLAMP], [])


def test_empty_load_region_names_the_load():
    outside = Load(Region((0.05, -INF, -INF), (0.06, INF, INF)), (1, 0, 0), "volume")
    with pytest.raises(InputError, match=r"loads\[0\]"):
        build_model(SIZE, 0.005, "hex1", [CLAMP], [outside])


def test_face_load_needs_boundary_plane():
    interior = Load(Region((0.02, -INF, -INF), (0.02, INF, INF)), (1, 0, 0), "face")
    with pytest.raises(InputError, match=r"loads\[0\].*boundary"):
        build_model(SIZE, 0.005, "hex1", [CLAMP], [interior])


@pytest.mark.parametrize("region, components, match", [
    (Region((0, 0, 0), (-1, 1, 1)), (0, 1, 2), "lo must not exceed hi"),
    (Region((-INF,) * 3, (0.0, INF, INF)), (3,), "components"),
    (Region((-INF,) * 3, (0.0, INF, INF)), (), "components"),
])
def test_bad_support(region, components, match):
    with pytest.raises(InputError, match=match):
        Support(region, components)


def test_bad_load_kind_and_force():
    with pytest.raises(InputError, match="kind"):
        Load(END, (1, 0, 0), "pressure")
    with pytest.raises(InputError, match="force"):
        Load(END, (1, 0), "volume")
    with pytest.raises(InputError, match="force"):
        Load(END, (1, float("nan"), 0), "volume")


def test_unaligned_region_rejected():
    mesh = box_mesh(SIZE, 0.005)
    with pytest.raises(InputError, match="node plane"):
        check_aligned(mesh, Region((-INF,) * 3, (0.0033, INF, INF)))


def test_slab_maps_to_elements_and_loads_sum():
    load = Load(END, (0, 0, -7.0), "volume")
    model = build_model(SIZE, 0.005, "hexs2", [CLAMP], [load], STEEL)
    assert 0.004 in model.mesh.p[0] and 0.039 in model.mesh.p[0]
    assert np.allclose(model.f_ext.reshape(-1, 3).sum(axis=0), [0, 0, -7.0])
    fixed_nodes = np.unique(model.fixed // 3)
    assert np.all(model.basis.doflocs[0, fixed_nodes] <= 0.004 + 1e-12)
    assert np.sum(model.basis.doflocs[0] <= 0.004 + 1e-12) == fixed_nodes.size
    vol = model.dx[elements_in(model.mesh, END)].sum()
    assert vol == pytest.approx(0.001 * 1e-4)


def test_readouts_consistent():
    model = build_model(SIZE, 0.005, "hex2", [CLAMP], [Load(END, (0, 0, -100.0), "volume")], STEEL)
    u = solve_linear(model).u
    avg = region_mean(model, u, END, 2)
    pts = probe(model, u, [[0.0395, 0.005, 0.005]])
    assert avg < 0 and pts[0, 2] == pytest.approx(avg, rel=0.02)
    with pytest.raises(InputError):
        region_mean(model, u, END, 5)


def test_unsupported_body_is_not_solved():
    free_y = Support(Region((-INF,) * 3, (0.0, INF, INF)), (0,))  # rigid modes remain
    model = build_model(SIZE, 0.005, "hex1", [free_y], [Load(END, (0, 1.0, 0), "volume")], STEEL)
    with pytest.raises(NotConvergedError):
        solve_linear(model, method="direct")


def test_point_load_on_nearest_node():
    model = build_model(SIZE, 0.005, "hex1", [CLAMP], [Load(Region((0.04, 0.0, 0.01), (0.04, 0.0, 0.01)),
                                                             (0, 0, -1.0), "point")], STEEL)
    node = np.flatnonzero(model.f_ext.reshape(-1, 3)[:, 2])
    assert node.size == 1 and np.allclose(model.basis.doflocs[:, node[0]], [0.04, 0.0, 0.01])
