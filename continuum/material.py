"""The material law of both solvers: St. Venant–Kirchhoff (eq. 7 of the paper).

``S = 2 mu E + lam tr(E) I`` with the Green–Lagrange strain ``E = (F^T F - I)/2``; first
Piola–Kirchhoff ``P = F S``, Cauchy ``sigma = F S F^T / det F``.  :class:`Material` holds
the constants; the array functions below evaluate the law on stacks of tensors
(``(..., 3, 3)``) for stress recovery on either side (the particle kernels have their own
register-level copy of the same formulas).
"""
from dataclasses import dataclass
import math

import numpy as np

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


def green_lagrange(H: np.ndarray) -> np.ndarray:
    """E = (H + H^T + H^T H) / 2 for a stack of displacement gradients H = F - I (..., 3, 3).

    Written in H, not as (F^T F - I)/2, so that strains of 1e-8 keep full precision."""
    return 0.5 * (H + np.swapaxes(H, -1, -2) + np.einsum("...ki,...kj->...ij", H, H))


def svk_pk2(E: np.ndarray, mu: float, lam: float) -> np.ndarray:
    """Second Piola–Kirchhoff stress S = 2 mu E + lam tr(E) I of strains (..., 3, 3)."""
    return 2.0 * mu * E + lam * np.trace(E, axis1=-2, axis2=-1)[..., None, None] * np.eye(3)


def cauchy(F: np.ndarray, S: np.ndarray) -> np.ndarray:
    """Cauchy stress F S F^T / det F of stacks of F and S (..., 3, 3)."""
    return F @ S @ np.swapaxes(F, -1, -2) / np.linalg.det(F)[..., None, None]


def von_mises(sigma: np.ndarray) -> np.ndarray:
    """Von Mises equivalent stress sqrt(3/2 s:s) of stress tensors (..., 3, 3), s the deviator."""
    dev = sigma - np.trace(sigma, axis1=-2, axis2=-1)[..., None, None] * np.eye(3) / 3.0
    return np.sqrt(1.5 * np.einsum("...ij,...ij->...", dev, dev))
