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


# --- free vibration and waves (code verification of the dynamics) --------------------------------
# Free-free bar in bending: x along the bar, deflection along z, rectangular section
# b (along y) x h (along z), I = b h^3 / 12, A = b h.

FREE_FREE_BETA1_L = 4.730040745
"""First positive root of cos(x) cosh(x) = 1 (free-free bar, rigid modes excluded)."""


def free_free_beta(n: int = 1) -> float:
    """beta_n L, the n-th positive root of cos(x) cosh(x) = 1."""
    import math
    from scipy.optimize import brentq

    guess = (n + 0.5) * math.pi
    return brentq(lambda x: math.cos(x) - 1.0 / math.cosh(x), guess - 0.5, guess + 0.5, xtol=1e-15, rtol=1e-15)


def euler_bernoulli_free_free(L: float, b: float, h: float, mat: Material, n: int = 1) -> float:
    """f_n [Hz] of a free-free Euler-Bernoulli bar of length L and section b x h (bending about y):
    (beta_n L)^2 / (2 pi) sqrt(E I / (rho A L^4)) (e.g. Rao, Vibration of Continuous Systems, ch. 11)."""
    import math

    bl = FREE_FREE_BETA1_L if n == 1 else free_free_beta(n)
    return bl ** 2 / (2 * math.pi) * math.sqrt(mat.E * h ** 2 / 12.0 / (mat.rho * L ** 4))


def free_free_mode_shape(x, L: float, n: int = 1):
    """Free-free Euler-Bernoulli mode phi_n(x) on [0, L], normalised to phi(0) = phi(L) = 1 (its largest
    |value|).  Orthogonal to the rigid modes (Int phi = Int x phi = 0): v_z = V phi(x) starts the mode
    without rigid drift."""
    import math

    import numpy as np

    bl = FREE_FREE_BETA1_L if n == 1 else free_free_beta(n)
    k = bl / L
    sigma = (math.cosh(bl) - math.cos(bl)) / (math.sinh(bl) - math.sin(bl))
    x = np.asarray(x, dtype=float)
    return 0.5 * (np.cosh(k * x) + np.cos(k * x) - sigma * (np.sinh(k * x) + np.sin(k * x)))


def free_free_mode_slope(x, L: float, n: int = 1):
    """d phi_n / dx of :func:`free_free_mode_shape`: with plane sections, the mode's axial
    displacement is ``-(z - z_c) w phi'(x)`` for a deflection ``w phi(x)`` along z."""
    import math

    import numpy as np

    bl = FREE_FREE_BETA1_L if n == 1 else free_free_beta(n)
    k = bl / L
    sigma = (math.cosh(bl) - math.cos(bl)) / (math.sinh(bl) - math.sin(bl))
    x = np.asarray(x, dtype=float)
    return 0.5 * k * (np.sinh(k * x) - np.sin(k * x) - sigma * (np.cosh(k * x) + np.cos(k * x)))


def _timoshenko_det(omega, L, EI, kGA, rhoA, rhoI):
    """Row-scaled determinant of the free-free boundary matrix of a Timoshenko beam (below cut-off)."""
    import math

    import numpy as np

    a2 = kGA * EI
    a1 = omega ** 2 * (kGA * rhoI + rhoA * EI)
    a0 = rhoA * omega ** 2 * (rhoI * omega ** 2 - kGA)
    disc = math.sqrt(a1 * a1 - 4 * a2 * a0)
    al2, be2 = (-a1 + disc) / (2 * a2), (a1 + disc) / (2 * a2)
    al, be = math.sqrt(al2), math.sqrt(be2)
    q = rhoA * omega ** 2 / kGA
    ca, sa, cb, sb = math.cosh(al * L), math.sinh(al * L), math.cos(be * L), math.sin(be * L)
    pa, pb = al2 + q, q - be2
    M = np.array([[pa, 0.0, pb, 0.0],                        # EI psi'(0) = 0
                  [pa * ca, pa * sa, pb * cb, pb * sb],      # EI psi'(L) = 0
                  [0.0, -1.0 / al, 0.0, 1.0 / be],           # kGA (w' - psi)(0) = 0
                  [-sa / al, -ca / al, -sb / be, cb / be]])  # kGA (w' - psi)(L) = 0
    M /= np.abs(M).max(axis=1, keepdims=True)
    return float(np.linalg.det(M))


def timoshenko_free_free(L: float, b: float, h: float, mat: Material, n: int = 1, kappa: float | None = None,
                         rotary_inertia: bool = True) -> float:
    """f_n [Hz] of a free-free Timoshenko bar (shear coefficient ``kappa``, default Cowper's), by the
    exact frequency equation: w = C1 cosh(a x) + C2 sinh(a x) + C3 cos(b x) + C4 sin(b x) with a^2, -b^2
    the roots in s^2 of  kGA EI s^4 + w^2 (kGA rho I + rho A EI) s^2 + rho A w^2 (rho I w^2 - kGA) = 0,
    and free ends EI psi' = kGA (w' - psi) = 0 (Timoshenko 1921; Han, Benaroya & Wei 1999)."""
    import math

    import numpy as np
    from scipy.optimize import brentq

    A, I = b * h, b * h ** 3 / 12.0
    kappa = cowper_shear_coefficient(mat.nu) if kappa is None else kappa
    rhoI = mat.rho * I if rotary_inertia else 0.0
    w_eb = 2 * math.pi * euler_bernoulli_free_free(L, b, h, mat, n)
    det = lambda w: _timoshenko_det(w, L, mat.E * I, kappa * mat.mu * A, mat.rho * A, rhoI)  # noqa: E731
    grid = np.linspace(0.05 * w_eb, 1.0001 * n * w_eb + 0.05 * w_eb, 400 * n)
    vals = np.array([det(w) for w in grid])
    roots = [brentq(det, grid[i], grid[i + 1], xtol=1e-14 * w_eb, rtol=1e-15)
             for i in range(len(grid) - 1) if vals[i] == 0.0 or vals[i] * vals[i + 1] < 0]
    if len(roots) < n:
        raise RuntimeError("Timoshenko root not bracketed")
    return roots[n - 1] / (2 * math.pi)


def bar_wave_speed(mat: Material) -> float:
    """Long-wave longitudinal speed of a slender bar with free lateral faces, sqrt(E / rho)."""
    return (mat.E / mat.rho) ** 0.5


def shear_wave_speed(mat: Material) -> float:
    """S-wave speed sqrt(mu / rho) (the P-wave speed is ``Material.p_wave_speed``)."""
    return (mat.mu / mat.rho) ** 0.5
