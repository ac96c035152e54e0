"""Progress of a long case: a throttled one-line report from the solvers' progress callback.

The static solvers call ``progress(info)`` as they go (:func:`hmps.static.result.notify`:
a dict with the method and steps / budget, or Newton and Krylov iterations, the read-out
change and the residual).  While a case runs, :func:`heartbeat` keeps the latest ``info``
(the callback only stores it: no cost in the solver loop) and a background thread writes
one line every ``HMPS_VV_PROGRESS`` seconds (default 15; 0 turns it off)::

    fig5_large_deformation/hmps_static_method=nk_... 1m45s: nk load 0.6 newton 2 krylov 1830 residual 3.1e-05

A task passes :func:`current` to its solver (``progress=current()``); with no case
running it is None and nothing is reported.  Worker processes send their lines to the
parent (:func:`set_sink`), which prints them above the bar.
"""
import contextlib
import os
import sys
import threading
import time

DEFAULT_INTERVAL = 15.0

_sink = None
_current = None
_interval = None


def set_interval(seconds):
    """Seconds between two progress lines in this process (None: ``HMPS_VV_PROGRESS``)."""
    global _interval
    _interval = seconds


def interval() -> float:
    """Seconds between two progress lines (:func:`set_interval`, else ``HMPS_VV_PROGRESS``; 0: none)."""
    if _interval is not None:
        return max(0.0, float(_interval))
    try:
        return max(0.0, float(os.environ.get("HMPS_VV_PROGRESS", DEFAULT_INTERVAL)))
    except ValueError:
        return DEFAULT_INTERVAL


def set_sink(sink):
    """Where this process writes its progress lines (a callable taking a line; None: stderr)."""
    global _sink
    _sink = sink


def emit(line: str):
    try:
        if _sink is not None:
            _sink(line)
        else:
            print(line, file=sys.stderr, flush=True)
    except Exception:  # noqa: BLE001 - reporting never fails a case
        pass


def current():
    """The progress callback of the case running in this process (None if none)."""
    return _current


def _clock(seconds: float) -> str:
    m, s = divmod(int(seconds), 60)
    h, m = divmod(m, 60)
    return f"{h}h{m:02d}m{s:02d}s" if h else (f"{m}m{s:02d}s" if m else f"{s}s")


def describe(info: dict | None) -> str:
    """One line of a solver's progress ``info``."""
    if not info:
        return "running (no solver progress reported)"
    parts = [str(info.get("method", ""))]
    if "stage" in info:
        parts.append(str(info["stage"]))
    if "load_factor" in info:
        parts.append(f"load {info['load_factor']:.3g}")
    if "steps" in info:
        parts.append(f"step {info['steps']}" + (f"/{info['budget']}" if info.get("budget") else ""))
    for key in ("newton", "krylov"):
        if key in info:
            parts.append(f"{key} {info[key]}")
    for key in ("change", "residual"):
        v = info.get(key)
        if isinstance(v, (int, float)):
            parts.append(f"{key} {v:.2e}")
    known = {"method", "stage", "load_factor", "steps", "budget", "newton", "krylov", "change", "residual"}
    parts += [f"{k} {v}" for k, v in info.items() if k not in known and isinstance(v, (int, float, str))]
    return " ".join(p for p in parts if p)


def shorten(label: str, width: int = 110) -> str:
    """``label`` cut in the middle to ``width`` characters (its end names the scene and its size)."""
    if len(label) <= width:
        return label
    head = (width - 3) * 2 // 5
    return label[:head] + "..." + label[len(label) - (width - 3 - head):]


class _Beat:
    def __init__(self, label: str, every: float):
        self.full, self.label, self.every, self.info = label, shorten(label), every, None
        self.t0 = time.monotonic()
        self.stop = threading.Event()

    def __call__(self, info):
        self.info = info

    def run(self):
        first = True
        while not self.stop.wait(self.every):  # the first line names the case in full, later ones shortened
            emit(f"  {self.full if first else self.label} {_clock(time.monotonic() - self.t0)}: {describe(self.info)}")
            first = False


@contextlib.contextmanager
def heartbeat(label: str, every: float | None = None):
    """While the block runs, :func:`current` is a progress callback and a line is written every
    ``every`` seconds (default :func:`interval`)."""
    global _current
    every = interval() if every is None else every
    beat = _Beat(label, every)
    previous, _current = _current, beat
    thread = None
    if every > 0:
        thread = threading.Thread(target=beat.run, daemon=True, name="hmps-vv-progress")
        thread.start()
    try:
        yield beat
    finally:
        beat.stop.set()
        if thread is not None:
            thread.join(timeout=1.0)
        _current = previous
