"""Read-outs: weighted sums of displacement components that the solvers evaluate as they go.

A read-out is ``sum_m wt[m] * u[idx[m], comp[m]]`` (:class:`hmps.kernels.types.Monitor`,
evaluated by :func:`hmps.kernels.types.evaluate`), e.g. the mean x-displacement of the
loaded end layer, or that minus the mean of the supported layer (an elongation).
"""
import numpy as np

from continuum.regions import Region
from continuum.scene import parse_components

from ..kernels.types import Monitor, evaluate
from ..setup.model import ParticleModel

__all__ = ["difference", "evaluate", "region_monitor"]


def region_monitor(model: ParticleModel, region: Region, component, name: str = "read-out") -> Monitor:
    """The mean of one displacement component over the particles of ``region``, as a Monitor."""
    idx = model.particles_in(region, name)
    (comp,) = parse_components(component, f"{name} component") if not isinstance(component, int) else (component,)
    return Monitor(idx.astype(np.int64), np.full(idx.size, comp, dtype=np.int64),
                   np.full(idx.size, 1.0 / idx.size))


def difference(a: Monitor, b: Monitor) -> Monitor:
    """Read-out ``a - b``."""
    return Monitor(np.concatenate([a.idx, b.idx]), np.concatenate([a.comp, b.comp]),
                   np.concatenate([a.wt, -b.wt]))

