"""Provenance records: what produced a result file, so a figure can be traced to its inputs.

Every result file of the project (case folders, HDF5 fields, calibration, continuum solutions,
the report) carries the dictionary returned by :func:`provenance`.
"""

from __future__ import annotations

import datetime as _dt
import getpass
import json
import platform
import socket
import subprocess
from collections.abc import Mapping
from functools import lru_cache
from importlib import metadata
from pathlib import Path
from typing import Any

from segflow import __version__

_PACKAGES = ("numpy", "scipy", "h5py", "MDAnalysis", "jinja2", "pydantic", "snakemake", "lammps")


@lru_cache(maxsize=1)
def _git_commit() -> str | None:
    root = Path(__file__).resolve().parent.parent
    try:
        out = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"],
            capture_output=True, text=True, timeout=5, check=True,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None


@lru_cache(maxsize=1)
def software_versions() -> dict[str, str]:
    """Versions of segflow, Python and the scientific packages it relies on."""
    versions = {"segflow": __version__, "python": platform.python_version()}
    for name in _PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    commit = _git_commit()
    if commit:
        versions["segflow_git_commit"] = commit
    return versions


def provenance(
    case: Mapping[str, Any] | None = None,
    *,
    engine: Mapping[str, Any] | None = None,
    inputs: Mapping[str, Any] | None = None,
    stage: str | None = None,
) -> dict[str, Any]:
    """Build the provenance record stored with every result.

    Parameters
    ----------
    case
        The full case description (as a JSON-able mapping), or ``None`` for results that do
        not derive from a single case.
    engine
        ``{"name": "lammps", "version": "22 Jul 2025 - Update 4", ...}`` for DEM-derived data.
    inputs
        Names (paths) of the files this result was computed from, with any settings.
    stage
        The pipeline stage that produced the result (``"dem"``, ``"fields"``, ``"continuum"``...).
    """
    return {
        "stage": stage,
        "created_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "host": socket.gethostname(),
        "user": getpass.getuser(),
        "software": software_versions(),
        "engine": dict(engine) if engine is not None else None,
        "case": dict(case) if case is not None else None,
        "inputs": dict(inputs) if inputs is not None else None,
    }


def to_json(record: Mapping[str, Any]) -> str:
    """Serialise a provenance record (numpy scalars and paths included)."""
    return json.dumps(record, sort_keys=True, default=_json_default)


def _json_default(obj: Any) -> Any:
    if isinstance(obj, Path):
        return str(obj)
    if hasattr(obj, "tolist"):
        return obj.tolist()
    if hasattr(obj, "model_dump"):
        return obj.model_dump(mode="json")
    raise TypeError(f"cannot serialise {type(obj).__name__} into provenance JSON")
