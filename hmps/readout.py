"""Read-outs: weighted sums of displacement components, evaluated inside the time loop.

A read-out is ``sum_m wt[m] * u[idx[m], comp[m]]`` (:class:`hmps.kernels.Monitor`), e.g.
the average x-displacement of the loaded end layer, or that minus the average of the
supported layer (an elongation).
"""
import numpy as np

from .kernels import Monitor
from .lattice import Region
from .model import ParticleModel, parse_components


def region_average(model: ParticleModel, region: Region, component, name: str = "read-out") -> Monitor:
    """Average of one displacement component over the particles of ``region``."""
    idx = model.particles_in(region, name)
    (comp,) = parse_components(component) if not isinstance(component, int) else (component,)
    return Monitor(idx.astype(np.int64), np.full(idx.size, comp, dtype=np.int64),
                   np.full(idx.size, 1.0 / idx.size))


def difference(a: Monitor, b: Monitor) -> Monitor:
    """Read-out ``a - b``."""
    return Monitor(np.concatenate([a.idx, b.idx]), np.concatenate([a.comp, b.comp]),
                   np.concatenate([a.wt, -b.wt]))


def evaluate(monitor: Monitor, u: np.ndarray) -> float:
    """Value of a read-out for a displacement field ``u``."""
    return float(np.dot(monitor.wt, u[monitor.idx, monitor.comp]))
