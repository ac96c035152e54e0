"""Cases: independent tasks named from their parameters, each cached in one result file.

A :class:`Case` is a task function and its parameters (JSON-serialisable, no machine
paths).  Running it writes ``<cache>/<study>/<name>.json`` (:mod:`.paths`) with the
parameters, the code version, the result and the wall time.  A case whose file holds the
same parameters and code version is not recomputed.  Files are written to a temporary
name and renamed, so an interrupted run leaves no half-written file and simply resumes.

The code version is a hash of the sources that compute numbers: ``continuum``, ``hmps``,
``fem_reference`` and the scenes and solver adapters of ``studies``; any change there
recomputes every case.  The study modules (which only build cases and report) are not
part of it.
"""
from dataclasses import dataclass, field
import hashlib
import json
import os
import pathlib
import re
import tempfile
import time

from . import paths
from .paths import ROOT

_VERSIONED = ["continuum", "hmps", "fem_reference", "studies/scenes", "studies/adapters"]


def code_version() -> str:
    """Hash of the solver and scene sources (first 12 hex digits)."""
    h = hashlib.sha256()
    for entry in _VERSIONED:
        path = ROOT / entry
        files = sorted(path.rglob("*.py")) if path.is_dir() else [path]
        for f in files:
            h.update(str(f.relative_to(ROOT)).encode())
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

    def path(self, cache: pathlib.Path) -> pathlib.Path:
        return cache / self.study / f"{self.name}.json"


def load_cached(case: Case, version: str, cache: pathlib.Path):
    """The cached record of ``case`` if its parameters and code version match, else None."""
    try:
        record = json.loads(case.path(cache).read_text())
    except (OSError, ValueError):
        return None
    if record.get("code_version") == version and record.get("params") == json.loads(json.dumps(case.params)):
        return record
    return None


def execute(case: Case, version: str, cache: pathlib.Path | None = None) -> dict:
    """Run one case (or take it from ``cache``, by default :func:`.paths.cache`) and return its record."""
    cache = paths.cache() if cache is None else pathlib.Path(cache)
    cached = load_cached(case, version, cache)
    if cached is not None:
        return cached
    t0 = time.perf_counter()
    result = case.task(**case.params)
    record = {"study": case.study, "task": case.task.__name__, "params": case.params,
              "code_version": version, "wall_time": time.perf_counter() - t0, "result": result}
    path = case.path(cache)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(suffix=".json", dir=path.parent)
    with os.fdopen(fd, "w") as fh:
        json.dump(record, fh, indent=1)
    os.replace(tmp, path)
    return record
