"""Closed-form solutions used as sanity checks of the FEM reference."""
from __future__ import annotations

from hmps.material import Material


def axial_bar(P: float, L: float, A: float, mat: Material) -> float:
    """Elongation of a bar under end force P: PL / (EA)."""
    return P * L / (mat.E * A)


def cowper_shear_coefficient(nu: float) -> float:
    """Timoshenko shear coefficient of a rectangular section, 10(1+nu)/(12+11nu) (Cowper 1966)."""
    return 10.0 * (1.0 + nu) / (12.0 + 11.0 * nu)


def euler_bernoulli_cantilever(P: float, L: float, b: float, h: float, mat: Material) -> float:
    """Tip deflection PL^3 / (3EI) of a cantilever with an end load, I = b h^3 / 12."""
    return P * L ** 3 / (3.0 * mat.E * b * h ** 3 / 12.0)


def timoshenko_cantilever(P: float, L: float, b: float, h: float, mat: Material) -> float:
    """Tip deflection PL^3/(3EI) + PL/(kappa G A) with Cowper's kappa."""
    shear = P * L / (cowper_shear_coefficient(mat.nu) * mat.mu * b * h)
    return euler_bernoulli_cantilever(P, L, b, h, mat) + shear


def fixed_fixed_midspan(P: float, L: float, b: float, h: float, mat: Material) -> float:
    """Small-deflection mid-span deflection PL^3/(192EI) + PL/(4 kappa G A) of a clamped–clamped beam."""
    eb = P * L ** 3 / (192.0 * mat.E * b * h ** 3 / 12.0)
    return eb + P * L / (4.0 * cowper_shear_coefficient(mat.nu) * mat.mu * b * h)
