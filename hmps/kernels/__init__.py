"""Numba kernels of the HMPS method and their Python entry points.

* :mod:`.types`    - Geometry / Physics / Loads / Monitor (the kernels' data), conventions
* :mod:`.tensor3`  - register-level 3x3 algebra and the SVK law
* :mod:`.passes`   - the stress pass (eqs. 5, 7) and the force pass (eqs. 9, 12, stabilization)
                     on the CSR geometry (off the time loop)
* :mod:`.layout`   - the step kernel's layout of a particle set: interior tiles, CSR lists
* :mod:`.twopass`  - the step kernel's two passes (Qt = Q - c H and G; force and fused update)
* :mod:`.constraints` - projection onto the mean-displacement constraints
* :mod:`.step`     - symplectic Euler (eqs. 10-11), prescribed displacements, the step loop
* :mod:`.energy`   - strain and stabilization energy sums
* :mod:`.evaluate` - internal force, gradients and energy of one state (Python level)
"""
from .evaluate import displacement_gradients, internal_force
from .types import Geometry, Loads, Monitor, Physics, evaluate

__all__ = ["Geometry", "Loads", "Monitor", "Physics", "displacement_gradients", "evaluate", "internal_force"]
