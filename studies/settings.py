"""Settings the studies share (each with its origin); a study's own settings stay in its module."""

RE_FACTOR = 2.1
"""Influence radius re / l0 of the paper's cases: the paper does not state re; 2.1 l0 is its
smallest stable choice (studies.stability.extreme: re -> l0 is refused, 2.1 is well conditioned)."""

NU_PER_L0 = 2500.0
"""Viscosity of the paper's DR / DLI runs, nu_MPS = 2500 m/s x l0: close to the largest the
default time step allows (stability-limited optimum, scaled with l0; studies.paper.fig3_viscosity)."""


def paper_spacing(quick: bool) -> float:
    """The particle spacing of Tables 1 and 2: the paper's 1 mm (quick: 2 mm)."""
    return 2e-3 if quick else 1e-3
