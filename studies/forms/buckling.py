"""Buckling of the voxel forms (part of study ``voxel_forms``): the lowest critical load factors
of each form under its design load in both solvers, and which member buckles first in each.

HMPS at k = 1, 2, 4 particles per voxel edge (1, 2 for the SIMP forms, :data:`K_MAX`) with E_a = 0
(the paper's method) and, in the full set, the stabilised E_a = E (Kondo et al.'s, 2.869 E here) at
k = 1, 2; the FEM (HexS2) on voxel / r, r = 1, 2, 3, with the
Richardson limit of each factor and its GCI (:mod:`.buckling_tasks`).  For mode 1 of each solve:
the member that carries it (:mod:`.mode_members`: the truss's members by name, otherwise the
voxel box of the top 10 % of the destabilising density), whether it is the FEM's member, and the
MAC of the voxel-mean displacements against the FEM's modes.  A solve with no factor within the
strain window of :mod:`continuum.stability` is a row with that message, not a failure.  Quick
set: k = 1, 2 and the FEM on the voxel mesh (r = 1).
"""
import math

import numpy as np
import pandas as pd

from continuum.convergence import richardson
from continuum.errors import InputError, NotConvergedError
from continuum.voxels import unpack

from ..harness.cases import Case
from ..harness.records import find
from ..harness.regression import FEM_RTOL, HMPS_RTOL, ORDER_ATOL, absolute, rel
from ..harness.report import save_figure, write_table
from ..settings import KONDO_EA
from ..user.compare import observed_order
from . import mode_members as mm
from .buckling_tasks import MODES, form_fem_buckling, form_hmps_buckling
from .pictures import draw_fields

NAME = "voxel_forms_buckling"
FULL = {"k": (1, 2, 4), "stabilised_k": (1, 2), "refinements": (1, 2, 3)}
QUICK = {"k": (1, 2), "stabilised_k": (), "refinements": (1,)}
K_MAX = {"cantilever": 2, "bridge": 2}
"""The largest k of a form's buckling in the full set where it is less than 4: the SIMP forms' k = 4
eigen-solves are estimated at a 5-6 GB factor / ~9 min (cantilever) and ~9 GB / ~25 min (bridge) from
the truss's growth from k = 2 to 4 (x28 memory, x57 time), and their FEM finds no factor within the
strain window (they are stocky: lambda in the thousands), so there is nothing to converge to."""
MAC_ATOL = 1e-3
"""Regression tolerance of a MAC: ARPACK's eigenvalue tolerance 1e-9 bounds the angle of a mode
of a simple eigenvalue to ~1e-9 / gap; 1e-3 leaves room for thread-order round-off in PARDISO."""


def plan(quick: bool) -> dict:
    return QUICK if quick else FULL


def form_ks(name: str, p: dict) -> tuple:
    """The k of form ``name``'s E_a = 0 buckling cases under plan ``p`` (:data:`K_MAX`)."""
    return tuple(k for k in p["k"] if k <= K_MAX.get(name, 4))


def cases(study: str, forms: dict, quick: bool) -> list:
    """HMPS (each k, E_a = 0; stabilised k) and FEM (one case over the meshes) of every form."""
    p, out = plan(quick), []
    for name, f in forms.items():
        out += [Case(study, form_hmps_buckling, dict(form=f, k=k, ea=0.0, modes=MODES)) for k in form_ks(name, p)]
        out += [Case(study, form_hmps_buckling, dict(form=f, k=k, ea=KONDO_EA, modes=MODES))
                for k in p["stabilised_k"]]
        out.append(Case(study, form_fem_buckling, dict(form=f, refinements=list(p["refinements"]), modes=MODES)))
    return out


def _lams(factors) -> list:
    return [factors[j] if j < len(factors) else math.nan for j in range(MODES)]


def fem_reference(meshes) -> dict:
    """Reference factors: the Richardson limit of each of the lowest three over the three finest
    meshes where all give it (with GCI and order), else the finest mesh's (GCI NaN)."""
    fine = _lams(meshes[-1]["factors"])
    out = {"lams": fine, "gci": math.nan, "order": math.nan, "kind": f"voxel/{meshes[-1]['refine']}"}
    if len(meshes) >= 3:
        try:
            fits = [richardson([m["h"] for m in meshes], [_lams(m["factors"])[j] for m in meshes])
                    if all(len(m["factors"]) > j for m in meshes) else None for j in range(MODES)]
        except (InputError, NotConvergedError) as e:
            return {**out, "note": f"no Richardson estimate: {e}"}
        out.update(lams=[f.value if f else math.nan for f in fits], gci=fits[0].gci_fine, order=fits[0].order,
                   kind="Richardson")
    return out


def _member(name: str, form: dict, occ, mode: dict):
    """(member text, the concentration's voxels, the name compared across solvers) of a mode."""
    density = mode["destabilising"]
    sel = mm.concentration(density)
    if name == "truss":
        labels, names = mm.truss_labels(form["args"], occ)
        member, share = mm.member(density, labels, names)
        text = f"{member} ({share:.0%} of the destabilising energy)"
    else:
        member, sel = None, mm.main_cluster(occ, sel, density)
        text = mm.describe(occ, sel)
    return f"{text}, moving along {mm.direction(mode['displacement'], sel)}", sel, member


def _mode_columns(name, form, occ, modes, fem_modes, fem_member) -> dict:
    """Member of mode 1, its sameness to the FEM's, and the MAC against the FEM's modes."""
    if not modes:
        return {}
    text, sel, key = _member(name, form, occ, modes[0])
    row = {"member of mode 1": text}
    if fem_modes and fem_member is not None:
        fsel, fkey = fem_member
        row["same member as FEM"] = (key == fkey) if key is not None else mm.overlap(sel, fsel) >= mm.SAME_MEMBER
        row["overlap with FEM"] = mm.overlap(sel, fsel)
        macs = [mm.mac(modes[0]["displacement"], fm["displacement"]) for fm in fem_modes]
        row["MAC 1-1"] = macs[0]
        row["best FEM mode"] = f"{int(np.argmax(macs)) + 1} (MAC {max(macs):.3f})"
    return row


def _form_rows(records, name: str, f: dict, p: dict) -> list:
    occ = unpack(f["voxels"])
    fem = find(records, form_fem_buckling, form=f)["result"]
    solved = [m for m in fem["meshes"] if "refused" not in m]
    ref = fem_reference(solved) if solved and solved[-1] is fem["meshes"][-1] else None
    fem_member = None
    if fem["modes"]:
        _, fsel, fkey = _member(name, f, occ, fem["modes"][0])
        fem_member = (fsel, fkey)
    rows = []
    for m in fem["meshes"]:
        row = {"form": name, "solver": "FEM", "k or mesh": f"voxel/{m['refine']}", "E_a / E": math.nan,
               "particles or dofs": m["n_dof"], **dict(zip(("λ1", "λ2", "λ3"), _lams(m["factors"]))),
               "note": m.get("refused", "")}
        if "refused" not in m:
            row.update({"strain at λ1": m["factors"][0] * m["strain_per_factor"],
                        "eigen-solve [s]": m["stats"]["wall_time"]})
        if m is fem["meshes"][-1]:
            row.update(_mode_columns(name, f, occ, fem["modes"], None, None))
        rows.append(row)
    if ref is not None and ref["kind"] == "Richardson":
        rows.append({"form": name, "solver": "FEM", "k or mesh": "Richardson", "particles or dofs": math.nan,
                     **dict(zip(("λ1", "λ2", "λ3"), ref["lams"])), "λ1 GCI": ref["gci"], "FEM order": ref["order"]})
    for ea, ks in ((0.0, form_ks(name, p)), (KONDO_EA, p["stabilised_k"])):
        hm = [find(records, form_hmps_buckling, form=f, k=k, ea=ea) for k in ks]
        lam1 = [r["result"]["factors"][0] if r["result"]["factors"] else math.nan for r in hm]
        for j, (k, r) in enumerate(zip(ks, hm)):
            res = r["result"]
            row = {"form": name, "solver": "HMPS", "k or mesh": f"k = {k}", "E_a / E": ea,
                   "particles or dofs": res["particles"], **dict(zip(("λ1", "λ2", "λ3"), _lams(res["factors"]))),
                   "note": res.get("refused", "")}
            if "refused" not in res:
                row.update({"strain at λ1": res["factors"][0] * res["strain_per_factor"],
                            "eigen-solve [s]": res["stats"]["wall_time"]})
            if ref is not None and not math.isnan(lam1[j]):
                row["HMPS/FEM λ1"] = lam1[j] / ref["lams"][0]
                if j == len(ks) - 1 and not any(math.isnan(v) for v in lam1):
                    row["observed order"] = observed_order([1.0 / kk for kk in ks], lam1, ref["lams"][0])
            row.update(_mode_columns(name, f, occ, res.get("modes", []), fem["modes"], fem_member))
            rows.append(row)
    return rows


def summarize(records, forms: dict, quick: bool) -> pd.DataFrame:
    """One row per form and solve (FEM meshes, their Richardson limit, HMPS per E_a and k)."""
    return pd.DataFrame([row for name, f in forms.items() for row in _form_rows(records, name, f, plan(quick))])


def mode_figure(records, name: str, f: dict, voxel: float, quick: bool):
    """Mode 1 of the finest HMPS (E_a = 0) beside the finest FEM mesh's: |voxel mean displacement|
    (each scaled to a largest value of 1); None if neither solver found a factor."""
    p, occ = plan(quick), unpack(f["voxels"])
    k = form_ks(name, p)[-1]
    fem = find(records, form_fem_buckling, form=f)["result"]
    hm = find(records, form_hmps_buckling, form=f, k=k, ea=0.0)["result"]
    fields = {}
    for label, res in ((f"HMPS, k = {k}, λ1 = ", hm),
                       (f"FEM, voxel/{p['refinements'][-1]}, λ1 = ", {"modes": fem["modes"],
                                                                      "factors": fem["meshes"][-1]["factors"]})):
        if res.get("modes"):
            amp = np.linalg.norm(np.asarray(res["modes"][0]["displacement"]), axis=1)
            grid = np.zeros(occ.shape)
            grid[occ] = amp / amp.max()
            fields[label + f"{res['factors'][0]:.4g}"] = grid
    if not fields:
        return None
    return draw_fields(occ, voxel, fields, f"{name}: buckling mode 1, |displacement| per voxel (max 1)", "|φ| / max")


def _reading(rows: pd.DataFrame) -> str:
    parts = []
    for name, g in rows.groupby("form", sort=False):
        fem = g[(g["solver"] == "FEM") & (g["k or mesh"] != "Richardson")].iloc[-1]
        hm = g[(g["solver"] == "HMPS") & (g["E_a / E"] == 0.0)].iloc[-1]
        fem_txt = (f"FEM λ1 {fem['λ1']:.4g} ({fem['member of mode 1']})" if not fem["note"]
                   else "FEM: no factor in the window")
        hm_txt = (f"HMPS {hm['k or mesh']} λ1 {hm['λ1']:.4g}" + (f" (HMPS/FEM {hm['HMPS/FEM λ1']:.3f}, MAC "
                                                                  f"{hm['MAC 1-1']:.3f})" if "MAC 1-1" in hm and
                                                                  not pd.isna(hm.get("MAC 1-1")) else "")
                  if not hm["note"] else f"HMPS {hm['k or mesh']}: no factor in the window")
        parts.append(f"{name}: {fem_txt}; {hm_txt}")
    return "Lowest critical load factors (times the design load): " + "; ".join(parts) + "."


NOTE = ("Linearised buckling (K0 + λ K_σ) φ = 0 about the linear solution under the form's design load (λ = 1). "
        "HMPS: re = 2.1 l0, ARPACK on the PARDISO factor of K0, E_a = 0 (paper) or Kondo et al.'s E_a = E (2.869 E here, stabilised). FEM: HexS2 on "
        "voxel / r, Richardson of each factor over r = 1, 2, 3 (GCI of λ1). Window: a factor counts if the "
        "linear pre-buckling strain λ ε0 (the largest principal strain of the design-load solution, at a particle or "
        "quadrature point) is at most 10 %; none: the note. Member of mode 1: the truss member holding the largest "
        "share of the mode's destabilising energy density -tr(∇φ S0 ∇φᵀ), otherwise the face-connected cluster of the "
        "top 10 % voxels of it that holds most of it (its voxel box; x/L along the span), and the axis the mode moves "
        "along there; same member: same truss member, or >= 50 % of the smaller top-10 % set in the other. MAC: voxel-mean "
        "displacements, HMPS mode 1 against FEM mode 1 (and the best-matching FEM mode) on the finest mesh. "
        "Observed order: slope of |HMPS - FEM| in l0 = voxel / k between the two finest k.")


def report(records, forms: dict, domains: dict, quick: bool) -> list:
    rows = summarize(records, forms, quick)
    reading = _reading(rows)
    outs = [write_table(rows, NAME, reading, quick, NOTE)]
    for name, f in forms.items():
        fig = mode_figure(records, name, f, domains[name].voxel, quick)
        if fig is not None:
            outs.append(save_figure(fig, f"{NAME}_{name}", f"{name}: buckling mode 1, HMPS beside the FEM.", quick))
    return outs


def regression(records, forms: dict, quick: bool) -> dict:
    """Per form: the FEM's and HMPS's λ1 (or their refusal, exactly), HMPS/FEM, MAC, order."""
    out = {}
    for _, r in summarize(records, forms, quick).iterrows():
        key = f"buckling {r['form']} {r['solver']} {r['k or mesh']}" + (
            f" ea={r['E_a / E']:g}" if r["solver"] == "HMPS" else "")
        if r["k or mesh"] == "Richardson":
            continue
        out[key + " refused"] = absolute(float(bool(r["note"])), 0)
        if r["note"]:
            continue
        out[key + " lambda1"] = rel(r["λ1"], FEM_RTOL if r["solver"] == "FEM" else HMPS_RTOL)
        if not pd.isna(r.get("HMPS/FEM λ1", math.nan)):
            out[key + " hmps/FEM"] = rel(r["HMPS/FEM λ1"], HMPS_RTOL)
        if not pd.isna(r.get("MAC 1-1", math.nan)):
            out[key + " MAC"] = absolute(r["MAC 1-1"], MAC_ATOL)
        if not pd.isna(r.get("observed order", math.nan)):
            out[key + " observed order"] = absolute(r["observed order"], ORDER_ATOL)
    return out
