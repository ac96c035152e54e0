"""Shared bits of the benchmarks: machine description, peak memory, atomic JSON output."""
import json
import os
import platform
import resource
import subprocess
import tempfile
from datetime import datetime, timezone


def peak_rss_mib() -> float:
    """Peak resident memory of this process so far [MiB] (Linux reports KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def provenance() -> dict:
    """Commit, date and machine of a measurement."""
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                                text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        commit = "unknown"
    return {"commit": commit, "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "machine": platform.machine(), "cpus": os.cpu_count(), "python": platform.python_version()}


def write_json(path, data):
    """Write ``data`` to ``path`` as strict JSON (NaN and infinities as null, NumPy values as plain
    numbers: :func:`studies.harness.jsonio.json_safe`) via a temporary file, so no half-written
    file is left."""
    from studies.harness.jsonio import json_safe
    os.makedirs(os.path.dirname(path), exist_ok=True)
    fd, tmp = tempfile.mkstemp(suffix=".json", dir=os.path.dirname(path))
    with os.fdopen(fd, "w") as fh:
        json.dump(json_safe(data), fh, indent=2, allow_nan=False)
    os.replace(tmp, path)
