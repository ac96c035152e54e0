"""Task functions of the study cases: JSON-serialisable parameters in, a dict out.

Scenes are named by their factory in :data:`studies.scenes.SCENES` so a case's
parameters stay plain data (and its result file name can be derived from them).
"""
import numpy as np

from . import run_fem, run_hmps
from .scenes import SCENES


def hmps_static(scene: str, scene_args: dict, method: str = "dr", re_factor: float = 2.1,
                weight: str = "eq4", ea: float = 0.0, history_points: int = 0, **solver_options) -> dict:
    """HMPS static solve of a scene: read-outs, theory, solver statistics, model size.

    ``history_points > 0`` keeps that many evenly spaced samples of the monitored
    read-out against time (for the viscosity figure).
    """
    sc = SCENES[scene](**scene_args)
    values, result, model = run_hmps.solve(sc, method, re_factor, weight, ea, **solver_options)
    out = {"readouts": values, "theory": sc.theory, "stats": result.stats,
           "particles": model.n, "pairs_per_particle": model.pairs / model.n}
    if history_points:
        k = np.unique(np.linspace(0, len(result.history) - 1, history_points).astype(int))
        out["history"] = {"t": ((k + 1) * result.dt).tolist(), "value": result.history[k].tolist()}
    return out


def fem_reference(scene: str, scene_args: dict, h: float, refinements=(1, 2, 3),
                  element: str = run_fem.REFERENCE_ELEMENT) -> dict:
    """Mesh-converged FEM read-outs of a scene (Richardson over three meshes) and their cost."""
    sc = SCENES[scene](**scene_args)
    ref = run_fem.reference(sc, h, tuple(refinements), element)
    stats = ref.pop("_stats")
    stats["n_dof"] = [int(n) for n in stats["n_dof"]]
    return {"readouts": ref, "theory": sc.theory, "stats": stats}


def hmps_fields(scene: str, scene_args: dict, vtu: str, method: str = "adr", re_factor: float = 2.1) -> dict:
    """Solve a scene, write its particle fields to ``vtu`` and return the mid-plane y = Ly/2
    slice (x, z, displacement, von Mises) for plotting."""
    from hmps.fields import stresses, write_vtu

    sc = SCENES[scene](**scene_args)
    values, result, model = run_hmps.solve(sc, method, re_factor)
    write_vtu(vtu, model, result.u)
    vm = stresses(model, result.u)["von_mises"]
    ymid = 0.5 * sc.size[1]
    sl = np.flatnonzero(np.abs(model.X0[:, 1] - ymid) <= 0.5 * sc.l0 + 1e-12)
    return {"readouts": values, "stats": result.stats, "vtu": vtu,
            "slice": {"x": model.X0[sl, 0].tolist(), "z": model.X0[sl, 2].tolist(),
                      "u": result.u[sl].tolist(), "von_mises": vm[sl].tolist()}}


def fem_fields(scene: str, scene_args: dict, h: float, points: list, refine: int = 1,
               element: str = run_fem.REFERENCE_ELEMENT) -> dict:
    """FEM displacement and (cell-averaged) von Mises stress at ``points`` of a scene."""
    from fem_reference.stress import cell_average, quadrature_stresses

    sc = SCENES[scene](**scene_args)
    model = run_fem.build_model(sc, h, element, refine)
    u = (run_fem.fem.solve_svk(model) if sc.nonlinear else run_fem.fem.solve_linear(model)).u
    pts = np.asarray(points, dtype=float)
    kin = "green" if sc.nonlinear else "linear"
    vm = cell_average(model, quadrature_stresses(model, u, kin)["von_mises"])
    cells = model.mesh.element_finder()(*pts.T)
    return {"u": run_fem.fem.probe(model, u, pts).tolist(), "von_mises": vm[cells].tolist(),
            "n_dof": int(model.n_dof)}
