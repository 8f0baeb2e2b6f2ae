"""segflow: size segregation in dense bidisperse granular flows, DEM and continuum side by side."""

from __future__ import annotations

import ctypes as _ctypes
import sys as _sys
from importlib import metadata as _metadata
from pathlib import Path as _Path

try:
    __version__ = _metadata.version("segflow")
except _metadata.PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

__all__ = ["__version__", "install_prefixes", "preload_mpi"]


def install_prefixes() -> list[_Path]:
    """Installation prefixes to search for the MPI library and launcher, most specific first.

    ``sys.prefix`` and ``sys.base_prefix``, then the prefix above every ``site-packages`` folder
    on ``sys.path`` (``<prefix>/lib/pythonX.Y/site-packages``): a ``pip install --user`` or an
    environment layered on another one keeps the ``mpich`` wheel's ``lib/`` there.
    """
    out: list[_Path] = []
    for p in (_sys.prefix, _sys.base_prefix):
        if _Path(p) not in out:
            out.append(_Path(p))
    for entry in _sys.path:
        path = _Path(entry)
        if path.name == "site-packages" and len(path.parents) >= 3:
            prefix = path.parents[2]
            if prefix not in out:
                out.append(prefix)
    return out


def preload_mpi() -> _Path | None:
    """Load the ``mpich`` wheel's ``libmpi.so.12`` globally, so that ``import lammps`` works.

    The PyPI ``lammps`` wheel's ``liblammps.so`` needs that library but does not say where it
    is; loading it once with ``RTLD_GLOBAL`` resolves it for every later ``import lammps``.
    Done at ``import segflow``; returns the library's path, or None where none was found (the
    engine subprocesses still get it through ``LD_LIBRARY_PATH``) or it could not be loaded.
    """
    for prefix in install_prefixes():
        lib = prefix / "lib" / "libmpi.so.12"
        if lib.exists():
            try:
                _ctypes.CDLL(str(lib), mode=_ctypes.RTLD_GLOBAL)
            except OSError:
                return None
            return lib
    return None


preload_mpi()
