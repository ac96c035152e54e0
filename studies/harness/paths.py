"""Where the studies read and write: the repository, the reports folder, the case cache.

Two environment variables move them (tests point both at temporary folders):

* ``HMPS_VV_REPORTS`` - the reports folder (default ``<repository>/reports``): tables,
  figures, ``.vtu`` fields and the index;
* ``HMPS_VV_CACHE``   - the case cache (default ``<reports>/cache``): one result file per case.

Both are read at every call, so worker processes started later see the same folders.
Paths stored in case parameters are relative to the reports folder, never absolute.
"""
import os
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[2]


def reports() -> pathlib.Path:
    """The reports folder."""
    return pathlib.Path(os.environ.get("HMPS_VV_REPORTS", ROOT / "reports"))


def cache() -> pathlib.Path:
    """The case cache folder."""
    return pathlib.Path(os.environ.get("HMPS_VV_CACHE", reports() / "cache"))


def out_dir(quick: bool) -> pathlib.Path:
    """The output folder of the full (``reports/``) or the quick set (``reports/quick/``)."""
    return reports() / ("quick" if quick else "")


def summaries(quick: bool) -> pathlib.Path:
    """The folder of the study summaries (one JSON file per study) from which the index
    ``README.md`` next to it is rebuilt."""
    return out_dir(quick) / "summaries"


def output_name(quick: bool, folder: str, name: str) -> str:
    """The name, relative to the reports folder, of an output file of the full or quick set
    (``vtu/x.vtu`` or ``quick/vtu/x.vtu``): what case parameters hold."""
    return str(pathlib.PurePosixPath("quick" if quick else "", folder, name))


def output_path(relative: str) -> pathlib.Path:
    """An output file named relative to the reports folder (as case parameters name them)."""
    p = pathlib.Path(relative)
    if p.is_absolute():
        raise ValueError(f"output paths in case parameters are relative to the reports folder, got {relative!r}")
    return reports() / p
