"""What :func:`hmps.static.preconditioners.build_preconditioner` returns: a callable
``M(r) ~ K^-1 r`` with the hooks the Newton loop uses to keep a factor-based preconditioner
working along a load path, and to release its memory.

* ``prepare(u)`` before a linear solve: rebuild at the state ``u`` if :meth:`observe` asked for it;
* ``iteration_cap(rtol)``: the CG iterations after which a rebuildable preconditioner counts as
  stopped working (the solve is then cut, the preconditioner rebuilt at u and the solve run again);
* ``observe(iterations, rtol, seconds)`` after a solve: the refresh policy;
* ``refresh(u)``: rebuild now (True if it could);
* ``release()``: free the factors (PARDISO memory) when the solve ends.

Refresh policy (factor-based kinds; built once at u = 0 and reused for every Newton iteration
and load step, which is what pays, see :mod:`hmps.static.preconditioners`): a solve that
needs more than ``max(refresh_its, refresh_ratio x expected, rebuild-time / iteration-time)``
CG iterations -- expected: the iterations the first solve's convergence rate predicts for
this tolerance -- marks the preconditioner stale and it is rebuilt at the current state
before the next solve.  So it is rebuilt only where a rebuild costs less than the
iterations it saves.
"""
import math
import time


class Preconditioner:
    """A preconditioner ``M(r)`` with ``info`` (set-up figures) and the refresh / release hooks."""

    kind = "preconditioner"
    rebuildable = False

    def __init__(self, apply=None, info=None, refresh_its=30, refresh_ratio=3.0, max_refreshes=10):
        self._apply = apply
        self.info = dict(info or {})
        self.refresh_its = refresh_its
        self.refresh_ratio = refresh_ratio
        self.max_refreshes = max_refreshes
        self.rate0 = None  # decades of residual reduction per iteration of the first solve
        self.pending = False
        self.rebuild_seconds = self.info.get("setup_time", 0.0)
        self.iteration_seconds = None
        self.refreshes = []  # (reason, seconds) of every rebuild
        self.solves = 0
        self.fresh = True  # built at the state of the coming solve: no cap, nothing to refresh

    def __call__(self, r):
        return self._apply(r)

    # --- refresh policy ------------------------------------------------------------------
    def expected_iterations(self, rtol):
        if self.rate0 is None or not rtol > 0:
            return None
        return math.log10(1.0 / rtol) / self.rate0

    def _limit(self, rtol):
        limit = float(self.refresh_its) if self.refresh_its is not None else math.inf
        exp = self.expected_iterations(rtol)
        if exp is not None:
            limit = max(limit, self.refresh_ratio * exp)
        if self.iteration_seconds:
            limit = max(limit, self.rebuild_seconds / self.iteration_seconds)
        return limit

    def iteration_cap(self, rtol):
        """CG iterations after which this preconditioner counts as stopped working (None: no cap)."""
        if self.fresh or not self.rebuildable or self.refresh_its is None \
                or len(self.refreshes) >= self.max_refreshes:
            return None
        return int(math.ceil(4 * self._limit(rtol))) + 10

    def observe(self, iterations, rtol, seconds):
        """Record a finished solve; mark the preconditioner stale if it needed too many iterations."""
        self.solves += 1
        self.fresh = False
        if iterations > 0 and seconds > 0:
            self.iteration_seconds = seconds / iterations
        if self.rate0 is None and iterations > 0 and rtol > 0:
            self.rate0 = max(math.log10(1.0 / rtol) / iterations, 1e-3)
            return
        if self.rebuildable and self.refresh_its is not None and iterations > self._limit(rtol) \
                and len(self.refreshes) < self.max_refreshes:
            self.pending = True

    def prepare(self, u):
        if self.pending:
            self.refresh(u, reason="slow solve")

    def refresh(self, u, reason="forced"):
        """Rebuild at the flat state ``u``; returns True if it did."""
        if not self.rebuildable or len(self.refreshes) >= self.max_refreshes:
            return False
        t0 = time.perf_counter()
        ok = self.rebuild(u)
        dt = time.perf_counter() - t0
        self.pending = False
        self.fresh = bool(ok)
        self.refreshes.append({"reason": reason, "seconds": dt, "ok": bool(ok)})
        self.rebuild_seconds = max(self.rebuild_seconds, dt)
        return ok

    def rebuild(self, u):  # pragma: no cover - overridden by the rebuildable kinds
        return False

    def release(self):
        """Free what the preconditioner holds (factors); it must not be applied afterwards."""

    def statistics(self) -> dict:
        """Figures for the solver's statistics (``StaticResult.info``)."""
        out = dict(self.info)
        out["refreshes"] = list(self.refreshes)
        return out
