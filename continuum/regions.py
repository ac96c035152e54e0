"""Regions: axis-aligned boxes in reference coordinates [m], the one region type of both solvers.

A :class:`Region` is the closed box ``lo <= x <= hi`` (``±inf`` for an open side).  A
region with ``lo == hi`` along one axis is a *plane* (a face region where the plane is a
body boundary), along all three a *point*.  How each solver selects from a region is
written once, in :mod:`continuum.scene`.
"""
import math
from typing import NamedTuple, Sequence

import numpy as np

from .errors import InputError


class Region(NamedTuple):
    """Axis-aligned box ``lo <= x <= hi`` in reference coordinates (use +-inf for open sides)."""

    lo: tuple
    hi: tuple

    def contains(self, points: np.ndarray, tol: float = 0.0) -> np.ndarray:
        """Boolean mask of the rows of ``points`` (n x 3) inside the box, widened by ``tol``."""
        lo = np.asarray(self.lo, dtype=float)
        hi = np.asarray(self.hi, dtype=float)
        return np.all((points >= lo - tol) & (points <= hi + tol), axis=1)

    def describe(self) -> str:
        return f"box {tuple(self.lo)}..{tuple(self.hi)}"


def slab(axis: int, lo: float, hi: float) -> Region:
    """Region of all points with ``lo <= x[axis] <= hi``."""
    a = [-math.inf] * 3
    b = [math.inf] * 3
    a[axis], b[axis] = lo, hi
    return Region(tuple(a), tuple(b))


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
