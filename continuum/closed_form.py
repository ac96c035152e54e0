"""Closed-form solutions of continuum problems: references for both solvers."""
from __future__ import annotations

from .material import Material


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


def elastica_cantilever(alpha: float) -> tuple[float, float, float]:
    """Inextensible elastica of a cantilever under a dead tip load normal to its axis.

    ``alpha = P L^2 / (E I)``.  Solves theta'' = -alpha cos(theta) on s in [0, 1] with
    theta(0) = 0 (clamped) and theta'(1) = 0 (no tip moment) by collocation
    (:func:`scipy.integrate.solve_bvp`, continued from small alpha), then integrates
    x' = cos(theta), y' = sin(theta).  Returns ``(v/L, u/L, theta_tip)``: the tip
    deflection along the load, the tip's shortening along the axis and the tip rotation.
    Tabulated by Bisshopp & Drucker (1945) and Mattiasson (1981); checked in the tests.
    """
    import numpy as np
    from scipy.integrate import cumulative_trapezoid, solve_bvp

    if not alpha > 0:
        raise ValueError(f"alpha = P L^2/(E I) must be > 0, got {alpha!r}")
    s = np.linspace(0.0, 1.0, 201)
    y = np.zeros((2, s.size))
    for a in np.linspace(min(alpha, 0.5), alpha, max(2, int(np.ceil(alpha / 0.5)) + 1)):
        sol = solve_bvp(lambda t, q, a=a: np.vstack([q[1], -a * np.cos(q[0])]),
                        lambda qa, qb: np.array([qa[0], qb[1]]), s, y, tol=1e-10, max_nodes=100000)
        if not sol.success:
            raise RuntimeError(f"elastica BVP failed at alpha = {a:g}: {sol.message}")
        y = sol.sol(s)
    fine = np.linspace(0.0, 1.0, 20001)
    theta = sol.sol(fine)[0]
    v = cumulative_trapezoid(np.sin(theta), fine)[-1]
    x = cumulative_trapezoid(np.cos(theta), fine)[-1]
    return float(v), float(1.0 - x), float(theta[-1])
