"""Problem set-up: a body of particles with its supports, prescribed displacements and loads.

    model = ParticleModel.box((0.04, 0.01, 0.01), l0=1e-3, re_factor=2.1, material=STEEL)
    model.fix(slab(0, 0, 1e-3), components="x")
    model.add_force(slab(0, 0.039, 0.04), (5000.0, 0, 0))

``ParticleModel`` only holds arrays and the constants derived from them (the kernels'
:class:`~hmps.kernels.types.Physics` and :class:`~hmps.kernels.types.Loads`, the step
kernel's :class:`~hmps.kernels.layout.Layout`), including the material of every particle
(a body of several materials, :class:`continuum.body.Body`, gives each particle the
material of its box: ``materials`` and ``material_id``); the physics
lives in :mod:`hmps.kernels`, time integration in :mod:`hmps.dynamics`, static solvers in
:mod:`hmps.static`.  It also checks that a static problem is well posed before a solver
starts (:meth:`ParticleModel.check_static_problem`).
"""
from dataclasses import dataclass, field
import math
import warnings

import numpy as np

from continuum.body import Body
from continuum.errors import InputError
from continuum.kinematics import describe_modes, free_rigid_modes
from continuum.material import STEEL, Material
from continuum.regions import Region
from continuum.scene import Load, Support, finite_vector

from ..kernels.constraints import project
from ..kernels.evaluate import internal_force
from ..kernels.layout import Layout
from .layout import build_layout
from ..kernels.types import NO_CONSTRAINTS, Geometry, Loads, Physics
from . import neighbors, weights
from .lattice import Lattice, body_lattice, select

DIMENSION = 3  # d of the MPS viscosity model, eq. (12)
RE_FAR = 6.0
"""re / l0 above which a model warns of its cost: 1.5 x the largest radius the studies test (4 l0)."""


@dataclass
class ParticleModel:
    """Particles of one body: reference lattice, fixed neighbourhoods, supports and loads."""

    lattice: Lattice
    l0: float
    re_factor: float
    material: Material  # the body's default material (the material of a homogeneous body)
    weight_kind: str
    geometry: Geometry
    n0: float
    lambda_L: float
    fext: np.ndarray = field(repr=False)  # external force per unit volume at full load (n, 3)
    mask: np.ndarray = field(repr=False)  # 1 free, 0 fixed (n, 3)
    u_fixed: np.ndarray = field(repr=False)  # prescribed displacement of the fixed DOFs at full load (n, 3)
    ea: float = 0.0  # stabilization coefficient E_a in units of E (0: off, the paper's method)
    mean_constraints: list = field(default_factory=list, repr=False)  # (particle indices, component)
    materials: tuple = ()  # the distinct materials of the particles (empty: (material,))
    material_id: np.ndarray = field(default=None, repr=False)  # index into materials per particle (n,)

    def __post_init__(self):
        if not self.materials:
            self.materials = (self.material,)
        self.materials = tuple(self.materials)
        if self.material_id is None:
            self.material_id = np.zeros(len(self.geometry.X0), dtype=np.int64)
        self.material_id = np.ascontiguousarray(self.material_id, dtype=np.int64)
        if self.material_id.shape != (len(self.geometry.X0),) or (
                len(self.material_id) and not 0 <= self.material_id.min() <= self.material_id.max() < len(self.materials)):
            raise InputError("materials", "material_id must give every particle an index into materials")

    @classmethod
    def box(cls, size, l0: float, re_factor: float = 2.1, material: Material = STEEL,
            weight: str = "eq4") -> "ParticleModel":
        """Fill the box ``[0, size]`` with particles at spacing ``l0``; ``re = re_factor * l0``."""
        return cls.from_body(Body.box(size, material), l0, re_factor, weight)

    @classmethod
    def from_body(cls, body: Body, l0: float, re_factor: float = 2.1, weight: str = "eq4") -> "ParticleModel":
        """Fill ``body`` (a union of boxes) with particles at spacing ``l0``; ``re = re_factor * l0``.
        Each particle takes the material of its box (:meth:`continuum.body.Body.material_index`)."""
        weights.get(weight)  # InputError naming 'weight' if unknown
        if not (math.isfinite(re_factor) and re_factor > 1.0):
            raise InputError("re", f"influence radius must exceed the spacing (re/l0 > 1), got {re_factor!r}")
        if re_factor > RE_FAR:
            neighbours = 4 / 3 * math.pi * re_factor ** 3  # lattice points within re, interior
            warnings.warn(f"re = {re_factor:g} l0 lies far outside the method's 2-4 l0: an interior particle has "
                          f"~{neighbours:.0f} neighbours, ~{neighbours / 32:.0f}x the work and memory per particle of "
                          "re = 2.1 l0 (32), and the answer drifts from the continuum's (studies radius_sweep: "
                          "HMPS/FEM 1.49 at 2.1 l0, 2.96 at 4 l0 on one cantilever)", stacklevel=3)
        lat = body_lattice(body, l0)
        X = lat.X
        # the materials the particles take, in the order of Body.materials()
        body_materials = body.materials()
        used, material_id = np.unique(body.material_index(X), return_inverse=True)
        materials = tuple(body_materials[k] for k in used)
        material = materials[0] if len(materials) == 1 else body.material
        re = re_factor * l0
        ptr, nbr = neighbors.neighbour_lists(X, re)
        w = neighbors.bond_weights(X, ptr, nbr, re, weight)
        A = neighbors.shape_matrices(X, ptr, nbr, w)
        Ainv = neighbors.checked_inverse(A, re_factor)
        n0, lam_L = neighbors.interior_constants(l0, re, weight)
        return cls(lattice=lat, l0=l0, re_factor=re_factor, material=material, weight_kind=weight,
                   geometry=Geometry(X, ptr, nbr, w, Ainv), n0=n0, lambda_L=lam_L,
                   fext=np.zeros_like(X), mask=np.ones_like(X), u_fixed=np.zeros_like(X),
                   materials=materials, material_id=material_id.ravel().astype(np.int64))

    # --- sizes -----------------------------------------------------------------
    @property
    def X0(self) -> np.ndarray:
        """Reference positions (n, 3)."""
        return self.geometry.X0

    @property
    def shape(self) -> tuple:
        """Cells of the lattice's bounding box along x, y, z."""
        return self.lattice.shape

    @property
    def n(self) -> int:
        return len(self.X0)

    @property
    def volume(self) -> float:
        """Particle volume l0^3."""
        return self.l0 ** 3

    @property
    def homogeneous(self) -> bool:
        """True if every particle has the same material."""
        return len(self.materials) == 1

    def material_values(self, name: str) -> np.ndarray:
        """A material property (``"E"``, ``"nu"``, ``"rho"``, ``"mu"``, ``"lam"``,
        ``"p_wave_speed"``) of every particle, shape (n,)."""
        return np.array([float(getattr(m, name)) for m in self.materials])[self.material_id]

    @property
    def density(self) -> np.ndarray:
        """Density of every particle (n,) [kg/m^3]."""
        return self.material_values("rho")

    @property
    def p_wave_speed(self) -> float:
        """The fastest P-wave speed over the model's materials [m/s]."""
        return max(m.p_wave_speed for m in self.materials)

    def kernel_layout(self) -> Layout:
        """The step kernel's layout of the particles (:mod:`hmps.kernels.layout`), built once."""
        cached = getattr(self, "_layout", None)
        if cached is None or cached[0] is not self.geometry or cached[1] is not self.material_id:
            cached = (self.geometry, self.material_id, build_layout(self.geometry, self.material_id, self.l0))
            self._layout = cached
        return cached[2]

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

    def fix(self, region: Region, components="xyz", name: str = "support", value=None) -> np.ndarray:
        """Hold displacement ``components`` of the particles in ``region`` at ``value``
        (None: zero; a 3-vector; or a function ``value(X) -> (n, 3)`` of their reference positions)."""
        return self.apply_support(Support(region, components, value), name)

    def apply_support(self, support: Support, name: str = "support") -> np.ndarray:
        """Apply a :class:`continuum.scene.Support` to the particles it selects (a held support
        fixes their DOFs, a mean support adds one constraint per component)."""
        idx = self.particles_in(support.region, name)
        comps = list(support.components)
        constrained = self.constrained_dofs()
        if support.kind == "mean":
            for c in comps:
                if np.any(self.mask[idx, c] == 0) or np.any(constrained[idx, c]):
                    raise InputError(name, f"a mean support on component {'xyz'[c]} shares degrees of freedom "
                                           "with another support")
                self.mean_constraints.append((idx.astype(np.int64), c))
            return idx
        if np.any(constrained[np.ix_(idx, comps)]):
            raise InputError(name, "holds degrees of freedom that a mean support constrains")
        self.mask[np.ix_(idx, comps)] = 0.0
        self.u_fixed[np.ix_(idx, comps)] = support.values_at(self.X0[idx], name)[:, comps]
        return idx

    def add_force(self, region: Region, total_force, name: str = "load") -> np.ndarray:
        """Spread a total force [N] evenly over the particles of ``region``."""
        force = np.asarray(finite_vector(total_force, f"{name} force"))
        idx = self.particles_in(region, name)
        self.fext[idx] += force / (len(idx) * self.volume)
        return idx

    def apply_load(self, load: Load, name: str = "load") -> np.ndarray:
        """Apply a :class:`continuum.scene.Load` (kinds "volume" and "plane": the total force
        spread over the particles of the region)."""
        if load.kind not in ("volume", "plane"):
            raise InputError(name, f"the particle solver takes volume and plane loads (a total force over "
                                   f"the particles of a region), got kind {load.kind!r}")
        return self.add_force(load.region, load.force, name)

    def add_body_force(self, region: Region, force_density, name: str = "load") -> np.ndarray:
        """A body force [N/m^3] on the particles of ``region`` (a constant 3-vector, or a
        function ``b(X) -> (n, 3)`` of their reference positions)."""
        idx = self.particles_in(region, name)
        if callable(force_density):
            b = np.asarray(force_density(self.X0[idx]), dtype=float)
            if b.shape != (len(idx), 3) or not np.all(np.isfinite(b)):
                raise InputError(f"{name} force density", f"the body-force function must return finite values of "
                                                          f"shape ({len(idx)}, 3), got {b.shape}")
        else:
            b = np.asarray(finite_vector(force_density, f"{name} force density"))
        self.fext[idx] += b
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
        return nu_mps * 2 * DIMENSION / (self.lambda_L * self.n0)

    def stabilization_coefficient(self, ea: float | None = None) -> np.ndarray:
        """Factor ``c_i = E_a E_i / (lambda_L n0)`` of the stabilization of every particle, shape
        (n,) (``ea`` None: the model's E_a, in units of each particle's E).

        The energy is ``(1/2) sum_i c_i sum_j w_ij |z_ij|^2`` with ``z_ij = u_j - u_i - H_i r0_ij``;
        the force on particle i ``sum_j w_ij (c_i z_ij - c_j z_ji)`` (:mod:`hmps.kernels.passes`)."""
        ea = self.ea if ea is None else float(ea)
        if not (math.isfinite(ea) and ea >= 0):
            raise InputError("ea", f"stabilization coefficient must be >= 0, got {ea!r}")
        return ea * self.material_values("E") / (self.lambda_L * self.n0)

    def physics(self, nu_mps: float = 0.0, ea: float | None = None) -> Physics:
        """The kernels' constants: per-particle Lamé constants, density and stabilization
        factor (arrays (n,)), and the viscosity factor (a scalar)."""
        return Physics(self.material_values("mu"), self.material_values("lam"), self.density,
                       self.viscosity_coefficient(nu_mps), self.stabilization_coefficient(ea))

    def constrained_dofs(self) -> np.ndarray:
        """Boolean (n, 3): the DOFs in a mean-displacement constraint."""
        out = np.zeros((self.n, 3), dtype=bool)
        for idx, c in self.mean_constraints:
            out[idx, c] = True
        return out

    def constraint_arrays(self):
        """``(c_ptr, c_dof, c_w)``: the mean constraints in CSR form over flat DOFs 3 i + c."""
        if not self.mean_constraints:
            return NO_CONSTRAINTS
        sizes = [len(idx) for idx, _ in self.mean_constraints]
        c_ptr = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        c_dof = np.concatenate([3 * idx + c for idx, c in self.mean_constraints]).astype(np.int64)
        c_w = np.concatenate([np.full(len(idx), 1.0 / len(idx)) for idx, _ in self.mean_constraints])
        return c_ptr, c_dof, c_w

    def constraint_matrix(self) -> np.ndarray:
        """The constraints as rows of a dense (m, 3n) matrix (small m: for checks, not for kernels)."""
        c_ptr, c_dof, c_w = self.constraint_arrays()
        C = np.zeros((len(c_ptr) - 1, 3 * self.n))
        for k in range(len(c_ptr) - 1):
            C[k, c_dof[c_ptr[k]:c_ptr[k + 1]]] = c_w[c_ptr[k]:c_ptr[k + 1]]
        return C

    @property
    def prescribed(self) -> bool:
        """True if a support prescribes a non-zero displacement."""
        return bool(np.any(self.u_fixed))

    def loads(self, ramp_time: float = 0.0) -> Loads:
        if not (math.isfinite(ramp_time) and ramp_time >= 0):
            raise InputError("ramp_time", f"must be >= 0, got {ramp_time!r}")
        return Loads(self.fext, self.mask, float(ramp_time), self.u_fixed, self.prescribed, *self.constraint_arrays())

    def applied_force(self) -> np.ndarray:
        """Total external force [N] on the free DOFs (sum over particles), at full load."""
        return (self.fext * self.mask).sum(axis=0) * self.volume

    def initial_state(self, scale: float = 1.0) -> np.ndarray:
        """Displacement (n, 3): ``scale`` times the prescribed values on the fixed DOFs, zero elsewhere."""
        return scale * self.u_fixed * (1.0 - self.mask)

    def reference_force(self, ea: float | None = None) -> float:
        """Norm of the out-of-balance force (per unit volume) of the starting state at full load,
        ``|mask (f_int(u0) + f_ext)|`` with ``u0`` the prescribed displacements (zero elsewhere):
        ``|mask f_ext|`` when nothing is prescribed.  Static residuals are measured relative to it."""
        out = self.fext * self.mask
        if self.prescribed:
            out = out + self.mask * internal_force(self, self.initial_state(), ea)
        return float(np.linalg.norm(self.project(out)))

    def project(self, x: np.ndarray) -> np.ndarray:
        """A copy of the force-like field ``x`` (n, 3 or flat) with the part the mean constraints
        carry (their reactions) removed: its orthogonal projection onto the constraint set."""
        out = np.array(x, dtype=float).ravel()
        if self.mean_constraints:
            project(out, *self.constraint_arrays(), np.zeros(0))
        return out.reshape(np.shape(x))

    # --- well-posedness ------------------------------------------------------------------
    def check_static_problem(self):
        """InputError unless the model is a well-posed static problem: something drives it (a
        load on free DOFs or a prescribed displacement), and no rigid-body motion that the
        supports leave free carries part of the load (no equilibrium would exist)."""
        free_load = self.project(self.fext * self.mask).ravel()
        driving = np.linalg.norm(free_load) > 1e-12 * np.linalg.norm(self.fext)
        if not (driving or self.prescribed):
            if np.any(self.fext):
                raise InputError("loads", "every loaded degree of freedom is held by a support: the load lies "
                                          "wholly on the supports and drives nothing")
            raise InputError("loads", "the model carries no load and prescribes no displacement")
        Q = free_rigid_modes(self.X0, self.mask.ravel() == 0, self.constraint_matrix())
        if Q.shape[1] and driving:
            driven = np.linalg.norm(Q.T @ free_load) / np.linalg.norm(free_load)
            if driven > 1e-8:
                names = describe_modes(Q, self.X0)
                raise InputError("supports", f"the supports leave {Q.shape[1]} rigid-body mode(s) free ({names}) "
                                             "and the load drives them: no static equilibrium exists; hold the "
                                             "body against these motions")

