"""DEM engines as modules (see :mod:`segflow.engines.base` for the protocol).

``ENGINES`` maps the ``engine:`` value of a case to its module; :func:`capabilities` is the
table of which cells and contact laws each runs correctly (README "Engines").
"""

from __future__ import annotations

from typing import Any

from segflow.engines import lammps, liggghts
from segflow.engines.base import Engine, check_engine, generic_refusal

#: engine name -> module; a new engine is one more module here
ENGINES: dict[str, Any] = {lammps.NAME: lammps, liggghts.NAME: liggghts}

#: engines the run driver can start (the others would render and validate only)
RUNNABLE = ("lammps", "liggghts")


def engine_for(case: Any) -> Any:
    """The engine module of a case description."""
    return ENGINES[case.engine]


def capabilities() -> dict[str, dict[str, tuple[str, ...]]]:
    """``{engine: {"cells": (...), "contact_models": (...)}}``."""
    return {name: {"cells": tuple(mod.CELLS), "contact_models": tuple(mod.CONTACT_MODELS)}
            for name, mod in ENGINES.items()}


__all__ = ["ENGINES", "RUNNABLE", "Engine", "capabilities", "check_engine", "engine_for",
           "generic_refusal"]
