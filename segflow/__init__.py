"""segflow: size segregation in dense bidisperse granular flows, DEM and continuum side by side.

Importing segflow (or ``postprocess``, ``continuum``) loads no engine and no MPI library: the
LAMMPS engine finds the mpich wheel's ``libmpi.so.12`` when it first starts
(:mod:`segflow.engines.lammps`), and a bare ``import lammps`` finds it through the
start-up hook :mod:`segflow_mpi_preload` that the wheel installs (docs/install.md).
"""

from __future__ import annotations

from importlib import metadata as _metadata

from segflow_mpi_preload import prefixes as install_prefixes

try:
    __version__ = _metadata.version("segflow")
except _metadata.PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

__all__ = ["__version__", "install_prefixes"]
