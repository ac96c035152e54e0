"""Building-structure examples: every scene file of examples/ run by HMPS against its converged FEM.

Claim checked: on members a structural engineer recognises (a wide-flange cantilever, the
same with a web opening, a fixed-base portal frame; the paper's cantilever as a file),
HMPS/FEM falls towards 1 as l0 shrinks, and the FEM of each body agrees with the
closed-form estimate its file states (Timoshenko with the web's shear area for the
H-beam, the slope-deflection sway for the frame) to within the simplifications those
estimates make (a few per cent; they ignore joint size, shear lag and stubby members).
The cases are the ones `python -m studies compare FILE` runs (:mod:`.compare`), so a
user's comparison and this study share one cache.  Quick set: the first spacing of each
file; full set: all of them.

    python -m studies run examples [--quick]
"""
import dataclasses
import math

import pandas as pd

from ..harness.paths import ROOT
from ..harness.regression import FEM_RTOL, HMPS_RTOL, rel
from ..harness.report import once_per_group, write_table
from ..scenes.files import load_scene, read_content
from . import compare

STUDY = "examples"
FOLDER = ROOT / "examples"


def files():
    """The example scene files, in name order."""
    return sorted(FOLDER.glob("*.toml"))


def _loaded(quick: bool):
    for f in files():
        content, _ = read_content(f)
        scene, spec = load_scene(f)
        if quick:
            spec = dataclasses.replace(spec, spacings=tuple(spec.spacings[:1]))
        yield f, content, scene, spec


def cases(quick: bool):
    return [c for _, content, scene, spec in _loaded(quick) for c in compare.cases(content, scene, spec)]


def _split(records, quick: bool):
    """The records of each example file: ``(file, scene, spec, records)``."""
    k = 0
    for f, content, scene, spec in _loaded(quick):
        n = len(spec.spacings) + 1
        yield f, scene, spec, records[k:k + n]
        k += n


def summarize(records, quick: bool) -> pd.DataFrame:
    frames = []
    for f, scene, spec, recs in _split(records, quick):
        rows, _ = compare.summarize(scene, spec, recs)
        rows.insert(0, "example", f.stem)
        theory = scene.theory or {}
        rows["closed form"] = [theory.get(q) for q in rows["read-out"]]
        rows["FEM / closed form"] = [fe / t if t else None for fe, t in zip(rows["FEM"], rows["closed form"])]
        frames.append(rows)
    return pd.concat(frames, ignore_index=True)


def report(records, quick: bool):
    df = summarize(records, quick)
    finest = df.groupby(["example", "read-out"], sort=False).last().reset_index()
    parts = [f"{r['example']} {r['read-out']} {r['HMPS/FEM']:.4f} at {r['l0 [mm]']:g} mm"
             + (f" (FEM/closed form {r['FEM / closed form']:.3f})" if r["FEM / closed form"] is not None
                and not (isinstance(r["FEM / closed form"], float) and math.isnan(r["FEM / closed form"])) else "")
             for _, r in finest.iterrows()]
    reading = "HMPS/FEM on the example members: " + "; ".join(parts) + "."
    note = ("Scene files: examples/*.toml (each states its body, supports, loads, read-outs, closed-form estimate "
            "and spacings). FEM: the file's element, Richardson over h, h/2, h/3, GCI its error estimate. "
            "Observed order: slope of |HMPS - FEM| between the two finest spacings (full set only). "
            "`python -m studies compare examples/NAME.toml` gives one file's table and error-against-time plot.")
    df = once_per_group(df, "observed order", ["example", "read-out"], keep="last")
    return [write_table(df, STUDY, reading, quick, note)]


def regression(records) -> dict:
    df = summarize(records, True)
    out = {}
    for _, r in df.iterrows():
        key = f"{r['example']} {r['read-out']} l0={r['l0 [mm]']:g}mm"
        out[f"{key} hmps/FEM"] = rel(r["HMPS/FEM"], HMPS_RTOL)
        out[f"{key} FEM"] = rel(r["FEM"], FEM_RTOL)
    return out
