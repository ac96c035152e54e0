"""What every static solver returns: the equilibrium and how it was reached.

Solvers report progress through an optional callback ``progress(info)`` (a dict with at
least the method and the steps or iterations so far); :func:`notify` calls it.  The
solvers never print or draw bars themselves: the caller (e.g. the studies layer) decides.
"""
from dataclasses import dataclass, field

import numpy as np


def notify(progress, **info):
    """Call ``progress(info)`` if a progress callback was given."""
    if progress is not None:
        progress(info)


@dataclass
class StaticResult:
    """An equilibrium found by a static solver, with how it was reached."""

    method: str
    u: np.ndarray = field(repr=False)
    readout: float
    steps: int
    sim_time: float
    wall_time: float
    residual: float
    readout_change: float
    dt: float
    nu_mps: float
    ramp_time: float
    history: np.ndarray = field(repr=False)  # read-out after every step
    energies: list = field(default_factory=list, repr=False)  # (t, {...}) per window if asked
    force_evaluations: int | None = None  # None: one a step (the dynamic protocols)
    iterations: int | None = None  # Newton iterations (solve_static "nk"); None: = steps
    info: dict = field(default_factory=dict, repr=False)  # solver-specific figures

    @property
    def stats(self) -> dict:
        """The numbers a report needs to say how this answer converged."""
        out = {k: getattr(self, k) for k in ("method", "readout", "steps", "sim_time", "wall_time", "residual",
                                            "readout_change", "dt", "nu_mps", "ramp_time")}
        out["force_evaluations"] = self.steps if self.force_evaluations is None else self.force_evaluations
        out["iterations"] = self.steps if self.iterations is None else self.iterations
        return out
