"""The step kernel's precomputed layout of a particle set (:class:`Layout`, built once per
model by :func:`hmps.setup.layout.build_layout`, plain NumPy): which particles take the table path of
:mod:`hmps.kernels.twopass` and in which tiles, and the compact CSR lists of the others.

* **Table path** (interior particles): the CSR row of particle i equals the lattice template
  (same index offsets, same ``r0`` to 1e-9 l0, same weights and ``A^-1`` to ``rtol``) and
  every neighbour has i's material label.  Then ``s_i = sum_j w r0_ij = 0`` exactly, the
  stabilization Laplacian ``sum_j w (c_i + c_j)(u_j - u_i)`` is ``2 c_i L(u)_i`` (``c``
  is constant over a label, :meth:`hmps.setup.model.ParticleModel.physics` makes it so)
  and every neighbour sum runs over a per-offset table of constants.  Offsets come in
  pairs ``+-o`` with ``w r0`` of opposite sign, so a half table suffices (16 entries at
  re = 2.1 l0); pass 2 uses per-axis lists of the non-zero ``(w r0)_b`` (10 per axis).
  Interior particles are grouped in tiles of <= ``TILE`` consecutive indices (runs
  merged across gaps of <= 8 other particles, whose lanes are computed and discarded); a
  tile starts and ends on an interior particle, so every access ``i +- o`` stays in [0, n).
* **CSR path** (all other particles: the shell of a box, material interfaces, irregular
  parts): compact neighbour lists of these particles only, with ``w`` and ``w r0`` per slot
  and ``s_i`` per particle.

Work items (parallel loop of each pass, in index order): interior tiles (``item >= 0``)
and chunks of ~TILE/3 CSR particles (``item = -1 - chunk``); every write of an item goes
to its own particles, so the items are independent.
"""
from collections import namedtuple

import numpy as np

TILE = 128  # longest interior tile; row stride of the per-thread scratch
NSCR = 16  # scratch rows: 0-8 B then Qt, 9-11 G, 12-14 f, 15 viscous Laplacian

Layout = namedtuple("Layout", [
    "n",                  # number of particles
    "tile_i0", "tile_len",  # interior tiles: first index, length (uint64, (nt,))
    "ax_ptr", "ax_off", "ax_c",  # per-axis lists: entries ax_ptr[b]:ax_ptr[b+1], index offset, (w r0)_b
    "lap_off", "lap_w",   # half table: index offset (uint64), weight
    "half_off", "half_c", "half_wl",  # half table padded to a multiple of 4: offset, w r0 (m, 3), w
    "ainv_t",             # A^-1 of the template (9,)
    "bidx", "bptr", "bnbr", "bw", "bwr0", "bainv", "bs",  # CSR particles: ids, rows, nbr, w, w r0, A^-1, s
    "run_ptr", "run_off", "run_len",  # runs of interior particles of tile t: run_ptr[t]:run_ptr[t+1]
    "cptr",               # CSR chunks: bidx[cptr[c]:cptr[c+1]]
    "items",              # parallel work items in index order: tile t (>= 0) or CSR chunk -1 - c
    "interior",           # bool (n,): which particles take the table path
    "label",              # int64 (n,): material label the classification used
])
"""Arrays built once by :func:`hmps.setup.layout.build_layout`."""


def check_uniform_per_label(layout: Layout, values: np.ndarray, name: str):
    """ValueError unless ``values`` (n,) is constant over each material label of ``layout``
    (what the table path assumes of the stabilization coefficient)."""
    values = np.asarray(values, dtype=float)
    lab = layout.label
    k = int(lab.max()) + 1 if lab.size else 0
    lo = np.full(k, np.inf)
    hi = np.full(k, -np.inf)
    np.minimum.at(lo, lab, values)
    np.maximum.at(hi, lab, values)
    if np.any(lo != hi):
        raise ValueError(f"{name} must be constant over each material label of the kernel layout")


def describe(layout: Layout) -> dict:
    """Sizes of the two paths (for reports)."""
    fg = layout
    nb = len(fg.bidx)
    return {"particles": fg.n, "interior": int(fg.n - nb), "csr": int(nb),
            "tiles": int(len(fg.tile_i0)),
            "mean_tile": float(fg.tile_len.mean()) if len(fg.tile_len) else 0.0,
            "tile_lanes_wasted": float(1 - (fg.n - nb) / fg.tile_len.sum()) if len(fg.tile_len) else 0.0,
            "work_items": int(len(fg.items)), "csr_chunks": int(len(fg.cptr) - 1),
            "template_neighbours": int(2 * len(fg.lap_off)),
            "axis_list_lengths": [int(x) for x in np.diff(fg.ax_ptr)],
            "csr_pairs": int(fg.bptr[-1]), "interior_pairs": int((fg.n - nb) * 2 * len(fg.lap_off))}
