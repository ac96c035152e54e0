"""Set-up of a particle model: the lattice, the fixed neighbourhoods, supports and loads.

* :mod:`.lattice`   - particles at the cell centres of a body, selection by regions
* :mod:`.neighbors` - neighbour lists, weights (eq. 4), shape matrices (eq. 6), MPS constants
* :mod:`.model`     - :class:`ParticleModel`: the problem the solvers take
"""
from .model import ParticleModel

__all__ = ["ParticleModel"]
