"""Thread limits of the static solvers: native libraries get at most Numba's thread count.

The studies run several single-threaded worker processes side by side (each with
``numba.set_num_threads(1)`` or ``NUMBA_NUM_THREADS=1``).  The particle kernels follow
Numba's count, but MKL (PARDISO's factorizations and solves), OpenBLAS (NumPy / SciPy
linear algebra) and the OpenMP runtime would each start a thread per core and
oversubscribe the machine.  :func:`solver_threads` limits every pool threadpoolctl knows
(``user_api`` "blas" and "openmp": OpenBLAS, MKL, libgomp / libiomp) to
``numba.get_num_threads()`` -- the count *now*, so a worker that lowered it is obeyed --
for the duration of a solve; the previous limits come back on exit.  Newton-Krylov
(:func:`hmps.static.newton_krylov.newton_krylov`) and
:func:`hmps.static.preconditioners.build_preconditioner` run inside it.  Entering costs
~2 ms (threadpoolctl inspects the loaded libraries), so it wraps whole solves, not
single products.  Without threadpoolctl it does nothing.
"""
import contextlib


def thread_count() -> int:
    """Numba's current thread count (what the solvers allow every native library)."""
    import numba
    return int(numba.get_num_threads())


def solver_threads():
    """Context manager: BLAS / MKL / OpenMP pools limited to :func:`thread_count` threads."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - threadpoolctl is a dependency
        return contextlib.nullcontext()
    return threadpool_limits(limits=thread_count())
