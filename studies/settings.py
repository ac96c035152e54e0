"""Settings the studies share (each with its origin); a study's own settings stay in its module."""
from hmps.analysis.stabilization_convention import kondo_factor

RE_FACTOR = 2.1
"""Influence radius re / l0 of the paper's cases: the paper does not state re; 2.1 l0 is its
smallest stable choice (studies.stability.extreme: re -> l0 is refused, 2.1 is well conditioned)."""

NU_PER_L0 = 2500.0
"""Viscosity of the paper's DR / DLI runs, nu_MPS = 2500 m/s x l0: close to the largest the
default time step allows (stability-limited optimum, scaled with l0; studies.paper.fig3_viscosity)."""


def paper_spacing(quick: bool) -> float:
    """The particle spacing of Tables 1 and 2: the paper's 1 mm (quick: 2 mm)."""
    return 2e-3 if quick else 1e-3

KONDO_EA = kondo_factor(RE_FACTOR, "eq4", "continuum", "paired")
"""The stabilised method's E_a / E: Kondo et al.'s (2010) recommended E_a = E converted to this
code's convention (2.869 at re = 2.1 l0 and the eq. 4 weight; the conversion and its check:
hmps.analysis.stabilization_convention, study verification_spectrum).  Every study that shows
HMPS's error shows it at E_a = 0 (the paper's method) and at this value side by side."""
