"""Problem set-up: a box body of particles with its supports and loads.

    model = ParticleModel.box((0.04, 0.01, 0.01), l0=1e-3, re_factor=2.1, material=STEEL)
    model.fix(slab(0, 0, 1e-3), components="x")
    model.add_force(slab(0, 0.039, 0.04), (5000.0, 0, 0))

``ParticleModel`` only holds arrays; the physics lives in :mod:`hmps.kernels`, the time
integration in :mod:`hmps.integrator` and the static protocols in :mod:`hmps.static`.
"""
from dataclasses import dataclass, field
import math

import numpy as np

from .errors import InputError
from .kernels import Geometry, Physics, Loads
from .lattice import Region, box_lattice, select
from .material import Material, STEEL
from . import neighbors

_AXES = {"x": 0, "y": 1, "z": 2}


def parse_components(components) -> list:
    """'xz' or (0, 2) -> [0, 2]."""
    if isinstance(components, str):
        try:
            return sorted({_AXES[c] for c in components.lower()})
        except KeyError:
            raise InputError("components", f"use letters from 'xyz', got {components!r}") from None
    comps = sorted(set(int(c) for c in components))
    if not comps or comps[0] < 0 or comps[-1] > 2:
        raise InputError("components", f"use indices 0, 1, 2, got {components!r}")
    return comps


@dataclass
class ParticleModel:
    """Particles of one body: reference lattice, fixed neighbourhoods, supports and loads."""

    X0: np.ndarray
    shape: tuple
    l0: float
    re_factor: float
    material: Material
    weight_kind: str
    geometry: Geometry
    n0: float
    lambda_L: float
    fext: np.ndarray = field(repr=False)
    mask: np.ndarray = field(repr=False)
    ea: float = 0.0  # stabilization coefficient E_a in units of E (0: off, the paper's method)

    @classmethod
    def box(cls, size, l0: float, re_factor: float = 2.1, material: Material = STEEL,
            weight: str = "eq4") -> "ParticleModel":
        """Fill the box ``[0, size]`` with particles at spacing ``l0``; ``re = re_factor * l0``."""
        if weight not in neighbors.WEIGHTS:
            raise InputError("weight", f"unknown weight {weight!r}; choose one of {neighbors.WEIGHTS}")
        if not (math.isfinite(re_factor) and re_factor > 1.0):
            raise InputError("re", f"influence radius must exceed the spacing (re/l0 > 1), got {re_factor!r}")
        X, shape = box_lattice(size, l0)
        re = re_factor * l0
        ptr, nbr = neighbors.neighbour_lists(X, re)
        rows = np.repeat(np.arange(len(X)), np.diff(ptr))
        w = neighbors.weight(np.linalg.norm(X[nbr] - X[rows], axis=1), re, weight)
        A = neighbors.shape_matrices(X, ptr, nbr, w)
        Ainv = neighbors.checked_inverse(A, re_factor)
        n0, lam_L = neighbors.interior_constants(l0, re, weight)
        return cls(X0=X, shape=shape, l0=l0, re_factor=re_factor, material=material,
                   weight_kind=weight, geometry=Geometry(X, ptr, nbr, w, Ainv),
                   n0=n0, lambda_L=lam_L, fext=np.zeros_like(X), mask=np.ones_like(X))

    # --- sizes -----------------------------------------------------------------
    @property
    def n(self) -> int:
        return len(self.X0)

    @property
    def volume(self) -> float:
        """Particle volume l0^3."""
        return self.l0 ** 3

    @property
    def pairs(self) -> int:
        """Number of directed neighbour pairs (CSR entries)."""
        return len(self.geometry.nbr)

    # --- regions, supports, loads ---------------------------------------------------
    def particles_in(self, region: Region, what: str = "region") -> np.ndarray:
        """Indices of particles in ``region``; InputError naming ``what`` if there are none."""
        idx = select(self.X0, region, self.l0)
        if idx.size == 0:
            raise InputError(what, f"{region.describe()} contains no particles")
        return idx

    def fix(self, region: Region, components="xyz", name: str = "support") -> np.ndarray:
        """Hold the given displacement components at zero for the particles in ``region``."""
        idx = self.particles_in(region, name)
        self.mask[np.ix_(idx, parse_components(components))] = 0.0
        return idx

    def add_force(self, region: Region, total_force, name: str = "load") -> np.ndarray:
        """Spread a total force [N] evenly over the particles of ``region``."""
        idx = self.particles_in(region, name)
        self.fext[idx] += np.asarray(total_force, dtype=float) / (len(idx) * self.volume)
        return idx

    def add_traction(self, region: Region, traction, area: float, name: str = "load") -> np.ndarray:
        """A uniform traction [Pa] on a face of ``area`` [m^2], carried by the particle layer ``region``."""
        if not area > 0:
            raise InputError("area", f"face area must be positive, got {area!r}")
        return self.add_force(region, np.asarray(traction, dtype=float) * area, name)

    def add_body_force(self, region: Region, force_density, name: str = "load") -> np.ndarray:
        """A body force [N/m^3] on the particles of ``region``."""
        idx = self.particles_in(region, name)
        self.fext[idx] += np.asarray(force_density, dtype=float)
        return idx

    def set_stabilization(self, ea: float):
        """Zero-energy-mode penalty E_a = ea * E (0 switches it off)."""
        if not (math.isfinite(ea) and ea >= 0):
            raise InputError("ea", f"stabilization coefficient must be >= 0, got {ea!r}")
        self.ea = float(ea)

    # --- kernel arguments -------------------------------------------------------------
    def viscosity_coefficient(self, nu_mps: float) -> float:
        """Factor of eq. (12): nu_MPS * 2d / (lambda_L n0) with d = 3."""
        if not (math.isfinite(nu_mps) and nu_mps >= 0):
            raise InputError("nu_mps", f"viscosity must be >= 0, got {nu_mps!r}")
        return nu_mps * 6.0 / (self.lambda_L * self.n0)

    def physics(self, nu_mps: float = 0.0) -> Physics:
        m = self.material
        stab = self.ea * m.E / (self.lambda_L * self.n0)
        return Physics(m.mu, m.lam, m.rho, self.viscosity_coefficient(nu_mps), stab)

    def loads(self, ramp_time: float = 0.0) -> Loads:
        if not (math.isfinite(ramp_time) and ramp_time >= 0):
            raise InputError("ramp_time", f"must be >= 0, got {ramp_time!r}")
        return Loads(self.fext, self.mask, float(ramp_time))

    def applied_force(self) -> np.ndarray:
        """Total external force [N] (sum over particles), as applied at full load."""
        return self.fext.sum(axis=0) * self.volume
