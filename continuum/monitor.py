"""The stability monitor of a nonlinear load path, shared by both solvers.

At every converged state of a path (load steps or arc-length steps) the monitor records

* the load factor and the tangent's lowest eigenvalue ``mu_min``, relative to the unloaded
  state's in the mass metric (``nu_min(u) / nu_min(0)``, ``K_T phi = nu M phi``: the lowest natural
  frequency squared of the prestressed state over the unloaded one's; 1 unloaded, ``1 -
  P/P_cr`` on an Euler column, 0 at a limit point or bifurcation, negative on an unstable
  branch), by the solver's eigen-solve (the last eigenvector starts the next one);
* the path tangent ``t = K_T^-1 f`` (f the reference load), which tells whether two converged
  states lie on one branch: along a smooth path the secant ``(u_k - u_k-1) / (lambda_k -
  lambda_k-1)`` is a mean of the tangents in between, so it is of the size of ``(t_k-1 + t_k) /
  2`` and points its way; a load-controlled Newton that jumps across a critical point to another
  branch lands a secant many times longer or pointing elsewhere (:data:`JUMP_RATIO`,
  :data:`JUMP_COSINE`).

The lowest eigenvalue itself comes from :func:`lowest_eigenvalue`: shift-invert about 0 returns the
eigenvalue NEAREST zero, which past a critical point need not be the lowest (a negative eigenvalue
that grows beyond the next positive one); the inertia of the factors (the count of negative pivots of
``K - sigma M``) says which it is, and a shift below the spectrum finds the lowest where it is not.

A load-controlled path that reaches ``mu_min < -MU_TOL`` (past a critical point: the state is
unstable, :data:`MU_TOL`) or jumps is *flagged* (``events``); with ``on_event="raise"`` the
run stops with :class:`~continuum.errors.NotConvergedError` carrying the path so far, so a
branch switch is never silent.  An arc-length path records the events (a limit point is where
``mu_min`` changes sign) and goes on.
"""
from __future__ import annotations

import numpy as np

from .errors import InputError, NotConvergedError

JUMP_RATIO = 4.0
"""A converged increment whose secant exceeds this multiple of the mean end tangent counts as a
jump: the secant of a smooth path lies between its tangents (mean-value theorem), and the
measured ratio on the imperfect column's knee stays below 2; a snap to another branch moves the
body by its own size while the end tangents stay small."""

JUMP_COSINE = 0.5
"""...or points more than 60 degrees away from it: the secant is the mean of the tangents along the
step, which turn little within one step of a smooth path (measured cosine > 0.9 on the imperfect
column's knee at 30 load steps); a Newton that lands on the opposite branch of an imperfect
column (measured at 10 load steps: a secant 1.3 times the tangent's length, pointing the other
way) is caught by the direction, not the length."""

EVENTS = ("raise", "flag")

MU_TOL = 1e-3
"""|mu_min| at or below this is zero to the monitor (a neutral mode, e.g. the rotation of a square
column's buckling plane about its axis, measured |mu| ~ 1e-7 (HMPS, LOBPCG) to 5e-4 (FEM, imperfect
mesh)); only a state with mu_min < -MU_TOL counts as unstable.  The eigen-solves resolve mu to
~1e-6 (LOBPCG's residual acceptance 1e-3, the eigenvalue error its square)."""


MAX_SHIFTS = 30
"""Shifts tried below zero by :func:`lowest_eigenvalue`, each twice as far as the last: from twice the
radius of the eigenvalues nearest zero, 30 doublings reach 1e9 times it (a spectrum wider than that on
the negative side is no load path's tangent)."""


def lowest_eigenvalue(nearest, negatives):
    """``(nu, phi, info)``: the lowest eigenvalue of a symmetric pencil ``K phi = nu M phi`` (M SPD) and
    its vector, from the solver's

    * ``nearest(sigma, k) -> (w, X)``: the k eigenvalues nearest ``sigma`` and their vectors (shift-invert
      about sigma on a factor of ``K - sigma M``);
    * ``negatives(sigma) -> int``: the count of eigenvalues below sigma (the negative pivots of the
      factor of ``K - sigma M``, Sylvester's law of inertia); a count on a larger space (an upper bound)
      is allowed, but 0 must mean none.

    With c eigenvalues below 0: c = 0, the nearest is the lowest (one shift-invert solve, no extra
    factor); else the c + 1 nearest zero, and if c of them are negative they are all the negative ones
    and the lowest is their minimum; else the missing ones lie below ``-r`` (r the radius of those
    found), and shifts ``sigma = -2 r, -4 r, ...`` are factorized until one has no negative pivot,
    about which the nearest eigenvalue is the lowest.  ``info``: ``negative`` (c), ``shifts`` (the shifts
    factorized)."""
    c = int(negatives(0.0))
    info = {"negative": c, "shifts": []}
    w, X = nearest(0.0, c + 1)
    w = np.asarray(w, dtype=float)
    if c == 0 or np.count_nonzero(w < 0.0) >= c:
        i = int(np.argmin(w))
        return float(w[i]), X[:, i], info
    sigma = -2.0 * float(np.max(np.abs(w)))
    for _ in range(MAX_SHIFTS):
        info["shifts"].append(sigma)
        if int(negatives(sigma)) == 0:
            w, X = nearest(sigma, 1)
            return float(w[0]), X[:, 0], info
        sigma *= 2.0
    raise NotConvergedError(f"no shift down to {sigma / 2:.3g} is below the tangent's spectrum "
                            f"({c} negative eigenvalues at 0)", stats=info)


class PathMonitor:
    """Records the stability of the converged states of a path; see the module docstring.

    ``lowest(u, X0) -> (mu, X)`` and ``tangent(u) -> t`` are the solver's (flat vectors);
    ``control``: "load" (flags, or raises with ``on_event="raise"``) or "arc-length" (records)."""

    def __init__(self, lowest, tangent, control: str = "load", on_event: str = "raise", name: str = "path"):
        if control not in ("load", "arc-length"):
            raise InputError("control", f"choose 'load' or 'arc-length', got {control!r}")
        if on_event not in EVENTS:
            raise InputError("on_event", f"choose one of {EVENTS}, got {on_event!r}")
        self.lowest_fn, self.tangent_fn = lowest, tangent
        self.control, self.on_event, self.name = control, on_event, name
        self.load_factors, self.mu, self.jump_ratios, self.jump_cosines, self.events = [], [], [], [], []
        self._last = None  # (load factor, u, t)
        self._X = None

    def __call__(self, load_factor: float, u: np.ndarray):
        """Record the converged state ``u`` at ``load_factor``; flag (or raise) a critical point or a jump."""
        u = np.asarray(u, dtype=float).ravel()
        mu, self._X = self.lowest_fn(u, self._X)
        t = self.tangent_fn(u) if self.control == "load" else None
        ratio = cosine = float("nan")
        if self._last is not None and t is not None:
            lam0, u0, t0 = self._last
            mean = 0.5 * (load_factor - lam0) * (t0 + t)
            du = u - u0
            ratio = float(np.linalg.norm(du) / np.linalg.norm(mean)) if np.any(mean) else float("inf")
            cosine = float(du @ mean / max(np.linalg.norm(du) * np.linalg.norm(mean), 1e-300))
        prev = self.mu[-1] if self.mu else None
        self.load_factors.append(float(load_factor))
        self.mu.append(mu)
        self.jump_ratios.append(ratio)
        self.jump_cosines.append(cosine)
        self._last = (float(load_factor), u, t)
        event = None
        if mu < -MU_TOL and (prev is None or prev >= -MU_TOL):
            event = (f"the lowest tangent eigenvalue became negative (mu {prev if prev is not None else float('nan'):.3g}"
                     f" -> {mu:.3g}): the path passed a critical point and this state is unstable")
        elif ratio > JUMP_RATIO or cosine < JUMP_COSINE:
            event = (f"the increment is {ratio:.1f} times the path tangent's, at a cosine of {cosine:.2f} to it: the "
                     "run jumped to another branch (a critical point between the two states)")
        if event is not None:
            self.events.append({"load_factor": float(load_factor), "event": event})
            if self.control == "load" and self.on_event == "raise":
                raise NotConvergedError(f"{self.name}, load-controlled, at load factor {load_factor:g}: {event}",
                                        stats=self.record())

    def record(self) -> dict:
        """The path's stability as plain data."""
        return {"load_factor": list(self.load_factors), "mu_min": list(self.mu),
                "jump_ratio": list(self.jump_ratios), "jump_cosine": list(self.jump_cosines),
                "events": list(self.events)}
