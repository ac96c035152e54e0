"""Scene vocabulary shared with the particle side: regions, supports, loads.

The contract (identical on both sides, so one scene definition drives both solvers):

* A body is the axis-aligned box ``[0, Lx] x [0, Ly] x [0, Lz]`` [m] in the reference
  configuration.
* A :class:`Region` is an axis-aligned box ``lo <= x <= hi`` in reference coordinates
  (``±inf`` for unbounded).  The particle side selects the particles whose centres lie
  inside it.  Particles sit at the cell centres of an ``l0`` lattice, so the region
  ``x in [0, 4 l0]`` holds the first four particle layers, i.e. a *slab of material* of
  thickness ``4 l0`` -- on the FEM side the same slab of elements.
* A region with ``lo == hi`` in one coordinate is a *plane* (a face region when the plane
  is a body boundary); with ``lo == hi`` in all three it is a *point*.
* A :class:`Support` fixes the listed displacement components (0, 1, 2 = x, y, z) to zero.
  FEM: every node (every degree-of-freedom location, mid-edge/face nodes of quadratic
  elements included) inside the closed region box is constrained.  A constrained particle
  slab of thickness ``n l0`` therefore maps onto all nodes of the FEM slab ``[0, n l0]``.
* A :class:`Load` is a *total* force vector [N] with a ``kind``:

  - ``"volume"``: spread uniformly over the material volume of the region (body force
    ``F / V_region`` integrated with the basis).  A loaded particle layer maps here: each of
    its ``n`` particles carries ``F / n``, i.e. uniform over the slab of thickness ``l0``.
  - ``"face"``: uniform traction ``F / A`` over a plane region on the body boundary.
  - ``"point"``: the whole force on the mesh node nearest the region's centre.  Its answer
    depends on the mesh (a point force has infinite local displacement in 3-D): use it only
    for orientation, never for a converged reference.
"""
from __future__ import annotations

import math
from typing import NamedTuple, Sequence

import numpy as np

from hmps.errors import InputError
from hmps.lattice import Region  # the one region type of the project

LOAD_KINDS = ("volume", "face", "point")


class Support(NamedTuple):
    """Zero displacement of ``components`` (subset of 0, 1, 2) at all nodes in ``region``."""

    region: Region
    components: tuple = (0, 1, 2)


class Load(NamedTuple):
    """Total force ``force`` [N] applied over ``region`` as ``kind`` (volume/face/point)."""

    region: Region
    force: tuple
    kind: str = "volume"
    name: str = "load"


def as_region(region, name: str = "region") -> Region:
    """Validate ``region`` (a Region or a ``(lo, hi)`` pair) and return it as a Region of floats."""
    try:
        lo, hi = region
        lo = tuple(float(v) for v in lo)
        hi = tuple(float(v) for v in hi)
    except (TypeError, ValueError) as exc:
        raise InputError(name, f"a region is a pair (lo, hi) of 3-sequences, got {region!r}") from exc
    if len(lo) != 3 or len(hi) != 3:
        raise InputError(name, f"lo and hi must have 3 components, got {lo!r}, {hi!r}")
    if any(math.isnan(v) for v in lo + hi):
        raise InputError(name, "region bounds must not be NaN")
    if any(a > b for a, b in zip(lo, hi)):
        raise InputError(name, f"lo must not exceed hi, got lo={lo}, hi={hi}")
    return Region(lo, hi)


def flat_axes(region: Region) -> tuple:
    """Axes along which the region has zero extent (lo == hi)."""
    return tuple(d for d in range(3) if region.lo[d] == region.hi[d])


def check_body(size: Sequence[float]) -> np.ndarray:
    """Validate the body size ``(Lx, Ly, Lz)`` and return it as an array."""
    arr = np.asarray(size, dtype=float)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise InputError("body", f"body size must be three positive finite lengths, got {size!r}")
    return arr


def check_support(support: Support, index: int) -> Support:
    """Validate one support; components must be a non-empty subset of (0, 1, 2)."""
    name = f"supports[{index}]"
    comps = tuple(int(c) for c in support.components)
    if not comps or any(c not in (0, 1, 2) for c in comps) or len(set(comps)) != len(comps):
        raise InputError(name, f"components must be a non-empty subset of (0, 1, 2), got {support.components!r}")
    return Support(as_region(support.region, name), comps)


def check_load(load: Load, index: int) -> Load:
    """Validate one load: known kind, finite 3-vector force, valid region."""
    name = f"loads[{index}] ({load.name})"
    if load.kind not in LOAD_KINDS:
        raise InputError(name, f"load kind must be one of {LOAD_KINDS}, got {load.kind!r}")
    force = np.asarray(load.force, dtype=float)
    if force.shape != (3,) or not np.all(np.isfinite(force)):
        raise InputError(name, f"force must be a finite 3-vector, got {load.force!r}")
    return Load(as_region(load.region, name), tuple(force), load.kind, load.name)
