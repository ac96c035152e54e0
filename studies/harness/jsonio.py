"""Strict JSON for every file the harness writes: no NaN or Infinity (``null`` instead).

Python's :mod:`json` writes ``NaN`` and ``Infinity`` by default, which other JSON readers
refuse.  :func:`json_safe` turns a value into plain JSON data (non-finite floats to
``None``, NumPy scalars and arrays to Python numbers and lists, tuples to lists), and
:func:`write_json` writes it atomically with ``allow_nan=False``, so an unsafe value is
an error at the writer and never a broken file.
"""
import json
import math
import os
import pathlib
import tempfile

import numpy as np

_UMASK = os.umask(0o022)
os.umask(_UMASK)
FILE_MODE = 0o666 & ~_UMASK
"""Mode of the files the harness writes (what ``open`` would give; ``mkstemp`` alone gives 0600)."""


def json_safe(value):
    """``value`` as plain JSON data: non-finite floats become None; NumPy values become
    Python numbers or lists; tuples and sets become lists; dict keys become strings."""
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, set, frozenset)):
        return [json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return json_safe(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return value if math.isfinite(value) else None
    if value is None or isinstance(value, str):
        return value
    if isinstance(value, pathlib.PurePath):
        return str(value)
    raise TypeError(f"not JSON data: {type(value).__name__} {value!r}")


def dumps(value, **kwargs) -> str:
    """Strict JSON text of ``value`` (through :func:`json_safe`)."""
    return json.dumps(json_safe(value), allow_nan=False, **kwargs)


def roundtrip(value):
    """``value`` as a reader of its JSON file sees it (what a cached record reads back as)."""
    return json.loads(dumps(value))


def write_json(path, value, indent=1, sort_keys=False):
    """Write ``value`` as strict JSON to ``path`` atomically (temporary file, then rename)."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    text = dumps(value, indent=indent, sort_keys=sort_keys) + "\n"
    fd, tmp = tempfile.mkstemp(suffix=".json", dir=path.parent)
    try:
        os.chmod(tmp, FILE_MODE)
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def read_json(path):
    """The data of a JSON file (None if it is missing or unreadable)."""
    try:
        return json.loads(pathlib.Path(path).read_text())
    except (OSError, ValueError):
        return None
