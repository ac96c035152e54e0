"""Stress measures and .vtu output."""
import meshio
import numpy as np

from continuum.regions import Region
from continuum.scene import Load, Support
from fem_reference import build_model, quadrature_stresses, solve_svk, write_vtu
from continuum.material import von_mises
from continuum.material import STEEL

INF = np.inf


def test_von_mises_of_uniaxial_and_shear():
    s = np.zeros((2, 3, 3))
    s[0, 0, 0] = 5.0
    s[1, 0, 1] = s[1, 1, 0] = 2.0
    assert np.allclose(von_mises(s), [5.0, 2.0 * np.sqrt(3.0)])


def test_cauchy_from_pk2_and_vtu_roundtrip(tmp_path):
    end = Region((0.02, -INF, -INF), (0.02, INF, INF))
    model = build_model((0.02, 0.01, 0.01), 0.005, "hexs2", [Support(Region((-INF,) * 3, (0.0, INF, INF)))],
                        [Load(end, (2e6, 0, 0), "face")], STEEL)
    res = solve_svk(model, n_steps=1)
    st = quadrature_stresses(model, res.u)
    F, S, sig = st["F"], st["pk2"], st["cauchy"]
    J = np.linalg.det(F)[..., None, None]
    assert np.allclose(J * np.linalg.solve(F, np.linalg.solve(F, sig).swapaxes(-1, -2)), S, atol=1e-6 * abs(S).max())
    path = tmp_path / "pull.vtu"
    write_vtu(path, model, res.u)
    back = meshio.read(path)
    assert back.points.shape[0] == model.mesh.nvertices
    assert np.allclose(back.point_data["displacement"][:, 0].max(), res.u[0::3].max())
    assert back.cell_data["von_mises"][0].shape == (model.mesh.nelements,)
