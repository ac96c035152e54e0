"""The particle set-up works a chunk of particles at a time (hmps.setup.neighbors.CHUNK) so that a
4M-particle model fits in memory; the claim tested here: the chunk size changes nothing.

* The neighbour lists equal the brute-force set of all pairs with 0 < |X_j - X_i| < re (a dense
  distance matrix: an independent reference), rows sorted by neighbour index.
* Weights, shape matrices and the step kernel's layout are the same arrays, bit for bit, for a
  chunk of 7 particles (every row range split) and for one chunk holding the whole body, on a
  two-material T-section (two boxes, a material interface, re-entrant corners: particles of
  both kernel paths and more than one neighbourhood pattern with the most neighbours).
"""
import numpy as np
import pytest

from continuum.body import Body, Box
from continuum.material import STEEL, Material
from hmps.setup import neighbors
from hmps.setup.lattice import body_lattice
from hmps.setup.layout import build_layout

L0 = 1e-3
RE = 2.1 * L0
SOFT = Material(E=70e9, nu=0.33, rho=2700.0)
T_BODY = Body((Box((0, 0, 0.008), (0.016, 0.012, 0.014), SOFT), Box((0, 0.004, 0), (0.016, 0.008, 0.008))), (), STEEL)


@pytest.fixture(scope="module")
def lattice_points():
    return body_lattice(T_BODY, L0).X


def test_neighbour_lists_are_the_brute_force_pairs(lattice_points):
    X = lattice_points
    ptr, nbr = neighbors.neighbour_lists(X, RE, chunk=7)
    d = np.linalg.norm(X[:, None, :] - X[None, :, :], axis=2)
    within = (d > 0) & (d < RE)
    assert np.array_equal(np.diff(ptr), within.sum(axis=1))
    for i in range(len(X)):
        assert np.array_equal(nbr[ptr[i]:ptr[i + 1]], np.flatnonzero(within[i]))


def test_set_up_arrays_do_not_depend_on_the_chunk(lattice_points):
    X = lattice_points
    n = len(X)
    label = T_BODY.material_index(X).ravel().astype(np.int64)
    built = {}
    for chunk in (7, n):
        ptr, nbr = neighbors.neighbour_lists(X, RE, chunk)
        w = neighbors.bond_weights(X, ptr, nbr, RE, "eq4", chunk)
        A = neighbors.shape_matrices(X, ptr, nbr, w, chunk)
        geo = (X, ptr, nbr, w, neighbors.checked_inverse(A, 2.1))
        built[chunk] = (ptr, nbr, w, A, build_layout(geo, label, L0, chunk=chunk))
    small, whole = built[7], built[n]
    for a, b in zip(small[:4], whole[:4]):
        assert np.array_equal(a, b)
    lay_s, lay_w = small[4], whole[4]
    assert 0 < lay_w.interior.sum() < n  # both paths present
    for name in lay_w._fields:
        assert np.array_equal(np.asarray(getattr(lay_s, name)), np.asarray(getattr(lay_w, name))), name
