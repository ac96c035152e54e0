"""Run a :class:`~studies.scene.Scene` with the HMPS particle solver."""
import numpy as np

from hmps.fields import stresses
from hmps.model import ParticleModel
from hmps.readout import difference, evaluate, region_average
from hmps.static import solve_static

from .scene import Scene


def build_model(scene: Scene, re_factor: float = 2.1, weight: str = "eq4", ea: float = 0.0) -> ParticleModel:
    """Particles of the scene's body at its spacing, with its supports and loads."""
    model = ParticleModel.box(scene.size, scene.l0, re_factor, scene.material, weight)
    for k, s in enumerate(scene.supports):
        model.fix(s.region, s.components, f"supports[{k}]")
    for k, load in enumerate(scene.loads):
        model.add_force(load.region, load.force, f"loads[{k}]")
    model.set_stabilization(ea)
    return model


def displacement_monitor(model: ParticleModel, readout):
    """The :class:`hmps.kernels.Monitor` of a displacement read-out."""
    mon = region_average(model, readout.region, readout.component)
    if readout.relative_to is not None:
        mon = difference(mon, region_average(model, readout.relative_to, readout.component))
    return mon


def read(model: ParticleModel, scene: Scene, u: np.ndarray) -> dict:
    """All read-outs of the scene for displacement field ``u``."""
    values, sigma = {}, None
    for name, r in scene.readouts.items():
        if r.quantity == "displacement":
            values[name] = r.scale * evaluate(displacement_monitor(model, r), u)
        else:
            sigma = stresses(model, u)["cauchy"] if sigma is None else sigma
            idx = model.particles_in(r.region, f"read-out {name}")
            values[name] = float(sigma[idx, r.component[0], r.component[1]].mean())
    return values


def solve(scene: Scene, method: str = "dr", re_factor: float = 2.1, weight: str = "eq4",
          ea: float = 0.0, **solver_options):
    """Static solution of ``scene`` by ``method`` (any of :data:`hmps.static.STATIC_METHODS`);
    returns (read-outs, StaticResult, model)."""
    model = build_model(scene, re_factor, weight, ea)
    monitor = displacement_monitor(model, scene.readouts[scene.monitor])
    result = solve_static(model, monitor, method=method, **solver_options)
    return read(model, scene, result.u), result, model
