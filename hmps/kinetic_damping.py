"""Kinetic damping: undamped pseudo-dynamics whose velocities are zeroed at each peak of
the total kinetic energy (Cundall; Topping & Khan).  No viscosity is needed.

The motion between resets is the undamped central-difference (symplectic Euler) update
of :func:`hmps.adaptive_dr.relax` (``mode=1``).  ``mass="gershgorin"`` (default) uses the
fictitious Gershgorin mass and dt = 1 of the adaptive dynamic relaxation (every DOF at
its own stability limit, so stiff boundary particles do not hold the rest back);
``mass="physical"`` keeps the density and 0.9x the estimated critical time step.
A peak is detected one step late (the kinetic energy fell): the displacement goes back
to the peak estimate ``u^n - (dt/2) v^(n-1/2)``, the velocities are zeroed and the motion
restarts with a half step ``v^(1/2) = (dt/2) a`` (restarting with a full step pumps the
modes near the stability limit: measured divergence after ~800 steps).
"""
from .adaptive_dr import MODE_KINETIC, pseudo_dynamic


def kinetic_damping(model, monitor, **options):
    """Static equilibrium by kinetic damping; options as :func:`hmps.adaptive_dr.pseudo_dynamic`."""
    return pseudo_dynamic(model, monitor, MODE_KINETIC, **options)
