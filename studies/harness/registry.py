"""The studies of the harness, by name, in the order ``make studies`` runs them.

A study is a module with ``STUDY`` (its name, also its cache folder and the stem of its
outputs), a docstring whose first line says what it answers, ``cases(quick)`` (the
:class:`~.cases.Case` list), ``report(records, quick)`` (the outputs it writes) and, if it
is part of the regression tier, ``regression(records)`` (named quantities with
tolerances, see :mod:`.regression`).
"""
import importlib

STUDIES = {
    # the paper's tables and figures
    "table1_axial": "studies.paper.table1_axial",
    "table2_shear": "studies.paper.table2_shear",
    "table3_spacing": "studies.paper.table3_spacing",
    "fig3_viscosity": "studies.paper.fig3_viscosity",
    "mises_fields": "studies.paper.mises_fields",
    "fig5_large_deformation": "studies.paper.fig5_large_deformation",
    # sensitivity
    "radius_sweep": "studies.sensitivity.radius_sweep",
    "error_vs_time": "studies.sensitivity.error_vs_time",
    # numerical stability
    "stability_timestep": "studies.stability.timestep",
    "stability_modes": "studies.stability.modes",
    "stability_incompressible": "studies.stability.incompressible",
    "stability_extreme": "studies.stability.extreme",
    "stability_viscosity": "studies.stability.viscosity",
}


def module(name: str):
    """The study module of ``name``; ValueError listing the valid names otherwise."""
    if name not in STUDIES:
        raise ValueError(f"unknown study {name!r}; valid: {', '.join(STUDIES)}")
    return importlib.import_module(STUDIES[name])


def description(name: str) -> str:
    """The first line of the study's docstring."""
    return (module(name).__doc__ or "").strip().splitlines()[0]
