"""Where Numba keeps the compiled kernels: one folder per version of the particle solver's sources.

Numba's on-disk cache checks only the source file a function is defined in, so a kernel
that inlines functions of another module (every kernel here inlines ``hmps.kernels.tensor3``
and the passes) would be read back stale after that other module changed.  Keying the
cache folder by a hash of every source file of ``hmps`` makes any change start from a fresh
folder.  The folder is ``$HMPS_VV_NUMBA_CACHE`` (or ``$NUMBA_CACHE_DIR``, or
``~/.cache/hmps-vv/numba``) ``/<hash>``; older folders are left to the user to remove.
This module must be imported before any kernel module (``hmps/__init__.py`` does).
"""
import hashlib
import os
import pathlib

import numba

_SOURCES = pathlib.Path(__file__).resolve().parent


def source_hash() -> str:
    """Hash of every ``.py`` file of ``hmps`` (relative names and contents), 12 hex digits."""
    h = hashlib.sha256()
    for f in sorted(_SOURCES.rglob("*.py")):
        h.update(str(f.relative_to(_SOURCES)).encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:12]


def configure():
    base = os.environ.get("HMPS_VV_NUMBA_CACHE") or os.environ.get("NUMBA_CACHE_DIR") or \
        str(pathlib.Path.home() / ".cache" / "hmps-vv" / "numba")
    folder = pathlib.Path(base) / source_hash()
    folder.mkdir(parents=True, exist_ok=True)
    numba.config.CACHE_DIR = str(folder)


configure()
