"""Task functions of the post-buckling study: an imperfect column loaded past its critical load,
by HMPS (Newton–Krylov load steps, :mod:`hmps.analysis.path`, or the dynamic load increment) and by the SVK FEM, each path
with its stability record (:mod:`continuum.monitor`).

Both solvers first compute their own critical load and first mode of the perfect column
(linearised buckling), offset the reference geometry by that mode in the x-z plane with the tip
at ``imperfection x length`` (:mod:`hmps.analysis.imperfection`, :mod:`fem_reference.imperfection`),
and load the imperfect column to ``load_ratio`` times their own critical load; every load step
records the scene's read-outs.  The load factor of a record is P / P_cr.
"""
import numpy as np

from fem_reference.buckling import critical_loads as fem_critical_loads
from fem_reference.imperfection import imperfect as fem_imperfect
from fem_reference.paths import run_path as fem_run_path
from hmps.analysis.buckling import critical_loads as hmps_critical_loads
from hmps.analysis.imperfection import imperfect as hmps_imperfect
from hmps.analysis.path import run_path
from hmps.static import solve_static

from ..harness.progress import current as current_progress
from ..scenes import SCENES
from ..scenes.columns import whole_cells
from . import run_fem, run_hmps


def plane_mode(X, modes, tip, axis: int = 2, other: int = 1) -> np.ndarray:
    """The combination of the (degenerate) modes ``(n, 3, k)`` with no mean ``other`` displacement
    over the points ``tip`` and a mean ``axis`` displacement of +1 there: the mode in the plane of
    the member's axis and ``axis`` (n, 3)."""
    m = modes[:, :, :2] if modes.shape[2] > 1 else modes
    a = m[tip, other, :].mean(axis=0)
    c = np.array([a[1], -a[0]]) if m.shape[2] > 1 and np.abs(a).max() > 0 else np.eye(m.shape[2])[0]
    phi = m @ c
    return phi / phi[tip, axis].mean()


def _path_record(values: dict, ratio: float) -> dict:
    return {"load_ratio": ratio, **{k: float(v) for k, v in values.items()}}


def hmps_postbuckling(scene: str, scene_args: dict, l0: float, load_ratio: float = 1.5, steps: int = 30,
                      imperfection: float = 1e-3, method: str = "nk", re_factor: float = 2.1,
                      ramp_periods: float = 10.0, nu_per_l0: float = 500.0, history_points: int = 300,
                      ea: float = 0.0) -> dict:
    """HMPS path of the imperfect column (``method`` "nk": ``steps`` load steps, each recorded and
    monitored; "dli": the dynamic load increment, its tip deflection against time, the ramp over
    ``ramp_periods`` periods of the unloaded column's first bending mode, viscosity ``nu_per_l0 l0``);
    stabilisation ``ea`` (in units of E; 0 is the paper's method) in the critical load, the path and
    the stability monitor alike."""
    sc = SCENES[scene](**scene_args)
    whole_cells(sc, l0)
    perfect = run_hmps.build_model(sc, l0, re_factor, ea=ea)
    buck = hmps_critical_loads(perfect, k=2)
    tip = perfect.particles_in(sc.readouts["tip_z"].region)
    phi = plane_mode(perfect.X0, buck.modes, tip)
    model = hmps_imperfect(perfect, imperfection * scene_args["length"] * phi)
    lam = float(buck.factors[0])
    model.fext *= load_ratio * lam
    mon = run_hmps.displacement_monitor(model, sc.readouts["tip_z"])
    out = {"critical_factor": lam, "particles": model.n, "theory": sc.theory, "buckling_stats": buck.stats}
    if method == "dli":
        period = first_period(sc, scene_args["length"])
        res = solve_static(model, mon, method="dli", ramp_time=ramp_periods * period, nu_mps=nu_per_l0 * l0,
                           progress=current_progress())
        k = np.unique(np.linspace(0, len(res.history) - 1, history_points).astype(int))
        t = (k + 1) * res.dt
        out["history"] = {"t": t.tolist(), "load_ratio": (load_ratio * np.minimum(t / res.ramp_time, 1.0)).tolist(),
                          "tip_z": res.history[k].tolist()}
        out["final"] = _path_record(run_hmps.read(model, sc, res.u), load_ratio)
        out["stats"] = res.stats
        return out
    path = []
    record = lambda s, x: path.append(_path_record(run_hmps.read(model, sc, x.reshape(-1, 3)), s * load_ratio))
    _, stability, stats = run_path(model, "load", load_factors=np.arange(1, steps + 1) / steps, record=record,
                                   name=sc.name)
    out.update(path=path, stability=stability, stats=stats)
    return out


def first_period(sc, length: float) -> float:
    """Period [s] of the first bending mode of the unloaded fixed–free column (Euler–Bernoulli,
    beta L = 1.8751): the time scale of the dynamic load increment's ramp."""
    b = sc.size[1]
    EI, rhoA = sc.material.E * b ** 4 / 12, sc.material.rho * b * b
    return 2 * np.pi / (1.8751 ** 2 * np.sqrt(EI / (rhoA * length ** 4)))


def fem_postbuckling(scene: str, scene_args: dict, h: float, refine: int = 1, load_ratio: float = 1.5,
                     steps: int = 30, imperfection: float = 1e-3, element: str = "hexs2") -> dict:
    """SVK FEM path of the imperfect column on the mesh ``h / refine``: ``steps`` equal load
    increments to ``load_ratio`` P_cr (cut back where Newton needs it), each recorded and monitored."""
    sc = SCENES[scene](**scene_args)
    perfect = run_fem.build_model(sc, h, element, refine)
    buck = fem_critical_loads(perfect, k=2)
    V = perfect.basis.nodal_dofs[0]
    modes = buck.modes.reshape(-1, 3, buck.modes.shape[1])[V]
    tip = np.flatnonzero(sc.readouts["tip_z"].region.contains(perfect.mesh.p.T, 1e-9))
    phi = plane_mode(perfect.mesh.p.T, modes, tip)
    model = fem_imperfect(perfect, imperfection * scene_args["length"] * phi)
    lam = float(buck.factors[0])
    model.f_ext = model.f_ext * (load_ratio * lam)
    path = []
    record = lambda s, u: path.append(_path_record(run_fem.read(model, sc, u), s * load_ratio))
    _, stability, stats = fem_run_path(model, "load", load_factors=np.arange(1, steps + 1) / steps, record=record,
                                       name=sc.name)
    stats["buckling"] = buck.stats
    return {"critical_factor": lam, "n_dof": int(model.n_dof), "path": path, "stability": stability,
            "theory": sc.theory, "stats": stats}
