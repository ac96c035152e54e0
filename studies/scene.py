"""One scene definition (body, supports, loads, read-outs, material) for both solvers.

Regions are axis-aligned boxes in reference coordinates (:class:`hmps.lattice.Region`).
A particle layer is a slab of material ``l0`` thick: a support on the slab
``[0, 4 l0]`` holds the first four particle layers on the particle side and every node
of that slab on the FEM side; a load on the slab ``[L - l0, L]`` is spread evenly over
its particles, or over its volume on the FEM side.
"""
from dataclasses import dataclass, field

from hmps.lattice import Region
from hmps.material import Material, STEEL


@dataclass(frozen=True)
class Support:
    """Displacement components ('x', 'xyz', ...) held at zero in ``region``."""

    region: Region
    components: str = "xyz"


@dataclass(frozen=True)
class Load:
    """A total force [N] spread evenly over the material of ``region``."""

    region: Region
    force: tuple


@dataclass(frozen=True)
class Readout:
    """Average of displacement component ``component`` over ``region``, minus that over ``relative_to``
    (``quantity="displacement"``), or the average Cauchy stress component ``(a, b)`` (``"stress"``)."""

    region: Region
    component: object
    quantity: str = "displacement"
    relative_to: Region | None = None
    scale: float = 1.0  # e.g. -1 to report a downward deflection as positive


@dataclass(frozen=True)
class Scene:
    """A boundary-value problem on the box ``[0, size]``, with its claim and reference values."""

    name: str
    size: tuple
    l0: float
    supports: tuple
    loads: tuple
    readouts: dict
    theory: dict = field(default_factory=dict)  # read-out name -> closed-form value
    material: Material = STEEL
    claim: str = ""
    nonlinear: bool = False
    monitor: str = ""  # the read-out that decides convergence of a dynamic run
    fem_supports: tuple = ()  # FEM-only supports removing rigid-body modes (exact by symmetry)
