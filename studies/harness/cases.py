"""Cases: independent tasks named from their parameters, each cached in one result file.

A :class:`Case` is a task function and its parameters (JSON-serialisable, no machine
paths).  Running it writes ``<cache>/<study>/<name>.json`` (:mod:`.paths`) with the
parameters, the code version, the result, the wall time and the provenance of the run
(commit, dirty flag, package versions, machine, Numba threads, date).  A case whose file
holds the same parameters and code version is not recomputed.  Files are strict JSON
(no NaN: ``null``, :mod:`.jsonio`), written to a temporary name and renamed, so an
interrupted run leaves no half-written file and simply resumes; a freshly computed record
is returned exactly as it reads back from its file.

The code version is a hash of the sources that compute numbers (:data:`VERSIONED`):
``continuum``, ``hmps``, ``fem_reference`` and the scenes and solver adapters of
``studies``; any change there recomputes every case.  The study modules (which only
build cases and report) are not part of it: their own hash is in the study summaries.
"""
from dataclasses import dataclass, field
import hashlib
import json
import pathlib
import re
import time

from . import jsonio, paths, progress, provenance
from .paths import ROOT

VERSIONED = ["continuum", "hmps", "fem_reference", "studies/scenes", "studies/adapters"]
_VERSIONED = VERSIONED  # the earlier name


def code_version() -> str:
    """Hash of the solver and scene sources (first 12 hex digits)."""
    h = hashlib.sha256()
    for entry in VERSIONED:
        path = ROOT / entry
        files = sorted(path.rglob("*.py")) if path.is_dir() else [path]
        for f in files:
            h.update(str(f.relative_to(ROOT)).encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:12]


def file_hash(*files) -> str:
    """Hash of source files (first 12 hex digits)."""
    h = hashlib.sha256()
    for f in files:
        f = pathlib.Path(f)
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:12]


def _slug(value) -> str:
    """Short file-name form of a parameter value (long values by their hash)."""
    if isinstance(value, float):
        value = f"{value:.6g}"
    text = re.sub(r"[^A-Za-z0-9.+-]", "", str(value))
    if len(text) > 40:
        text = hashlib.sha256(json.dumps(value, sort_keys=True).encode()).hexdigest()[:10]
    return text


@dataclass(frozen=True)
class Case:
    """One task of a study: ``task(**params)`` returns a JSON-serialisable dict."""

    study: str
    task: object
    params: dict = field(hash=False)

    @property
    def name(self) -> str:
        parts = [self.task.__name__] + [f"{k}={_slug(v)}" for k, v in sorted(self.params.items())]
        return "_".join(parts)

    @property
    def label(self) -> str:
        """``study/name``: how progress lines and errors name the case."""
        return f"{self.study}/{self.name}"

    def path(self, cache: pathlib.Path) -> pathlib.Path:
        return cache / self.study / f"{self.name}.json"


def load_cached(case: Case, version: str, cache: pathlib.Path):
    """The cached record of ``case`` if its parameters and code version match, else None."""
    record = jsonio.read_json(case.path(cache))
    if not isinstance(record, dict):
        return None
    if record.get("code_version") == version and record.get("params") == jsonio.roundtrip(case.params):
        return record
    return None


def previous_wall_time(case: Case, cache: pathlib.Path):
    """Wall time of the last computation of ``case`` in ``cache``, of any code version (None if none):
    the first estimate of what it costs."""
    record = jsonio.read_json(case.path(cache))
    if isinstance(record, dict) and record.get("params") == jsonio.roundtrip(case.params):
        t = record.get("wall_time")
        return float(t) if isinstance(t, (int, float)) else None
    return None


def run_provenance(version: str) -> dict:
    """What a record says about the code and machine that computed it (see :mod:`.provenance`)."""
    return provenance.of_code(VERSIONED, version)


def execute(case: Case, version: str, cache: pathlib.Path | None = None, prov: dict | None = None,
            force: bool = False) -> dict:
    """Run one case (or take it from ``cache``, by default :func:`.paths.cache`, unless ``force``)
    and return its record.

    ``prov`` is the provenance of this run (:func:`run_provenance`; computed here if not given).
    While the task runs, its solver's progress is reported (:mod:`.progress`)."""
    cache = paths.cache() if cache is None else pathlib.Path(cache)
    cached = None if force else load_cached(case, version, cache)
    if cached is not None:
        return cached
    prov = dict(run_provenance(version) if prov is None else prov)
    prov.update(numba_threads=provenance.numba_threads(), date=provenance.now())
    t0 = time.perf_counter()
    with progress.heartbeat(case.label):
        result = case.task(**case.params)
    record = {"study": case.study, "task": case.task.__name__, "params": case.params,
              "code_version": version, "wall_time": time.perf_counter() - t0, "provenance": prov,
              "result": result}
    record = jsonio.roundtrip(record)
    jsonio.write_json(case.path(cache), record)
    return record
