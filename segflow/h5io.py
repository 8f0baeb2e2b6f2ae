"""The project's HDF5 layout, shared by DEM fields, measurements and continuum solutions.

A file explains itself:

* root attribute ``provenance``: JSON from :func:`segflow.provenance.provenance` (case
  description, engine and its version, software versions, inputs);
* root attribute ``segflow_layout``: the layout version (``"1"``);
* root attribute ``kind``: what the file holds (``"fields"``, ``"measurements"``,
  ``"continuum"``, ``"calibration"``...);
* every dataset has attributes ``units`` (a string, ``"1"`` for dimensionless) and
  ``description``; coordinate datasets additionally have ``axis``.

Files are written atomically: to a temporary file in the same folder, flushed, fsynced, then
renamed over the final name, so no half-written file is ever left under the final name. They
get the permissions of any file the user creates (``0666`` less the umask), not ``mkstemp``'s
private ``0600``.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from segflow.provenance import to_json

LAYOUT_VERSION = "1"


@dataclass(frozen=True)
class Dataset:
    """An array with its units and a one-line description."""

    data: Any
    units: str
    description: str


def _umask() -> int:
    """The process umask (read by setting it and putting it back)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` only on success."""
    final = Path(path)
    final.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{final.name}.", suffix=".tmp", dir=final.parent)
    os.fchmod(fd, 0o666 & ~_umask())  # mkstemp's 0600 would survive the rename
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        with open(tmp_path, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp_path, final)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise


def write_text_atomic(path: str | os.PathLike[str], text: str) -> None:
    """Write a text file atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def _write_group(group: h5py.Group, items: Mapping[str, Any]) -> None:
    for name, item in items.items():
        if isinstance(item, Dataset):
            ds = group.create_dataset(name, data=np.asarray(item.data))
            ds.attrs["units"] = item.units
            ds.attrs["description"] = item.description
        elif isinstance(item, Mapping):
            _write_group(group.create_group(name), item)
        else:
            raise TypeError(
                f"HDF5 item {name!r} must be a segflow.h5io.Dataset or a mapping of them, "
                f"got {type(item).__name__}"
            )


def write_h5(
    path: str | os.PathLike[str],
    datasets: Mapping[str, Any],
    *,
    kind: str,
    provenance: Mapping[str, Any],
    attrs: Mapping[str, Any] | None = None,
) -> Path:
    """Write datasets (nested mappings become groups) atomically with provenance.

    ``attrs`` are extra root attributes; non-scalar values are stored as JSON strings.
    """
    final = Path(path)
    with atomic_path(final) as tmp, h5py.File(tmp, "w") as fh:
        fh.attrs["segflow_layout"] = LAYOUT_VERSION
        fh.attrs["kind"] = kind
        fh.attrs["provenance"] = to_json(provenance)
        for key, value in (attrs or {}).items():
            if isinstance(value, str | int | float | np.integer | np.floating):
                fh.attrs[key] = value
            else:
                fh.attrs[key] = json.dumps(value, default=_default)
        _write_group(fh, datasets)
    return final


def _default(obj: Any) -> Any:
    if hasattr(obj, "tolist"):
        return obj.tolist()
    raise TypeError(type(obj).__name__)


def read_provenance(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The provenance record of a segflow HDF5 file."""
    with h5py.File(path, "r") as fh:
        return json.loads(fh.attrs["provenance"])
