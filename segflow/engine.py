"""Compatibility shim: the LAMMPS engine lives in :mod:`segflow.engines.lammps`.

Older code imports ``engine_command``, ``engine_env``, ``lammps_binary``, ``lammps_version``,
``EngineError`` ... from here; they are the LAMMPS module's.
"""

from __future__ import annotations

from segflow.engines.lammps import (
    LAUNCHERS,
    EngineError,
    engine_command,
    engine_env,
    ensure_lammps_importable,
    install_preload_pth,
    lammps_binary,
    lammps_version,
    mpi_lib_dir,
    mpirun_binary,
    split_launcher,
)

__all__ = [
    "LAUNCHERS", "EngineError", "engine_command", "engine_env", "ensure_lammps_importable",
    "install_preload_pth", "lammps_binary", "lammps_version", "mpi_lib_dir", "mpirun_binary",
    "split_launcher",
]
