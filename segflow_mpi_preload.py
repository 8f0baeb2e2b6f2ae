"""Start-up hook of the segflow wheel: a bare ``import lammps`` finds the MPI library.

The PyPI ``lammps`` wheel's ``liblammps.so`` needs ``libmpi.so.12`` but does not say where it
is; the ``mpich`` wheel puts it in ``<prefix>/lib``. The wheel installs
``segflow_mpi_preload.pth`` next to this module; Python runs that line at start-up, and it
registers a finder that, on the first ``import lammps``, loads the library once with
``RTLD_GLOBAL`` and steps aside. It waits for that import, rather than loading at start-up,
because the prefix that holds the library may be added to ``sys.path`` by a later ``.pth``
(a layered environment, ``pip install --user``), and so that interpreters that never import
LAMMPS load nothing. Standard library only, so that start-up never imports segflow;
segflow's LAMMPS engine uses the same search (``segflow.engines.lammps``).
"""

from __future__ import annotations

import ctypes
import sys
from pathlib import Path

LIBRARY = "libmpi.so.12"


def prefixes() -> list[Path]:
    """``sys.prefix``, ``sys.base_prefix``, then the prefix of every ``site-packages`` on
    ``sys.path`` (``<prefix>/lib/pythonX.Y/site-packages``)."""
    out: list[Path] = []
    for p in (sys.prefix, sys.base_prefix):
        if Path(p) not in out:
            out.append(Path(p))
    for entry in sys.path:
        path = Path(entry)
        if path.name == "site-packages" and len(path.parents) >= 3 and path.parents[2] not in out:
            out.append(path.parents[2])
    return out


def library() -> Path | None:
    """The first ``<prefix>/lib/libmpi.so.12`` of :func:`prefixes`, or None."""
    for prefix in prefixes():
        lib = prefix / "lib" / LIBRARY
        if lib.exists():
            return lib
    return None


def preload() -> Path | None:
    """Load :func:`library` globally; its path, or None (none found or it could not be
    loaded: ``import lammps`` then says why)."""
    lib = library()
    if lib is None:
        return None
    try:
        ctypes.CDLL(str(lib), mode=ctypes.RTLD_GLOBAL)
    except OSError:
        return None
    return lib


class LammpsImportHook:
    """A meta-path finder that finds nothing: it preloads the library when ``lammps`` is
    first looked up, removes itself and lets the normal finders import the module."""

    @classmethod
    def find_spec(cls, name: str, path: object = None, target: object = None) -> None:
        if name == "lammps" or name.startswith("lammps."):
            if cls in sys.meta_path:
                sys.meta_path.remove(cls)
            preload()


def install() -> None:
    """Register the hook once (the ``.pth`` line calls this)."""
    if LammpsImportHook not in sys.meta_path:
        sys.meta_path.insert(0, LammpsImportHook)
