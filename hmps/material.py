"""Linear-elastic constants for the St. Venant–Kirchhoff law (eq. 7 of the paper).

``S = 2 mu E + lam tr(E) I`` with the Green–Lagrange strain ``E``.  The same law is
used by the particle solver and by the FEM reference, so both read it from here.
"""
from dataclasses import dataclass
import math

from .errors import InputError


@dataclass(frozen=True)
class Material:
    """Isotropic elastic material: Young's modulus E [Pa], Poisson's ratio nu, density rho [kg/m^3]."""

    E: float = 210e9
    nu: float = 0.3
    rho: float = 7850.0

    def __post_init__(self):
        if not (math.isfinite(self.E) and self.E > 0):
            raise InputError("E", f"Young's modulus must be positive and finite, got {self.E!r}")
        if not (math.isfinite(self.nu) and -1.0 < self.nu < 0.5):
            raise InputError("nu", f"Poisson's ratio must lie in (-1, 0.5), got {self.nu!r}")
        if not (math.isfinite(self.rho) and self.rho > 0):
            raise InputError("rho", f"density must be positive and finite, got {self.rho!r}")

    @property
    def mu(self) -> float:
        """Shear modulus G = E / (2 (1 + nu))."""
        return self.E / (2.0 * (1.0 + self.nu))

    @property
    def lam(self) -> float:
        """Lamé's first constant."""
        return self.E * self.nu / ((1.0 + self.nu) * (1.0 - 2.0 * self.nu))

    @property
    def p_wave_speed(self) -> float:
        """c = sqrt((lam + 2 mu) / rho), the fastest wave of the continuum."""
        return math.sqrt((self.lam + 2.0 * self.mu) / self.rho)


STEEL = Material()
"""The paper's material: E = 210 GPa, nu = 0.3, rho = 7850 kg/m^3."""
