"""Helpers: synthetic particle systems with known answers for the postprocess tests."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
from scipy.signal import lfilter

from postprocess.frame import Box, CaseData, Contacts, Frame, Species

DATA = Path(__file__).resolve().parents[1] / "data" / "postprocess"
VENV = Path(__file__).resolve().parents[2] / ".venv"


def two_species(d_small: float = 1.0, d_large: float = 1.5, rho: float = 1.0) -> list[Species]:
    return [Species(1, "small", d_small, rho, rising=False),
            Species(2, "large", d_large, rho, rising=True),
            Species(3, "base", d_small, rho, frozen=True)]


def make_case(species: list[Species] | None = None, **kw) -> CaseData:
    return CaseData.synthetic(species or two_species(), **kw)


def make_frame(case: CaseData, x: np.ndarray, types: np.ndarray, box: Box, *,
               v: np.ndarray | None = None, step: int = 0, time: float = 0.0,
               contacts: Contacts | None = None, xu: np.ndarray | None = None) -> Frame:
    table = {s.type: s for s in case.species}
    lut = {s.type: k for k, s in enumerate(case.flowing)}
    types = np.asarray(types, dtype=np.int64)
    radius = np.array([table[t].diameter / 2 for t in types])
    rho = np.array([table[t].density for t in types])
    n = types.size
    return Frame(
        step=step, time=time, box=box, ids=np.arange(1, n + 1), types=types,
        species=np.array([lut.get(t, -1) for t in types], dtype=np.int64), radius=radius,
        mass=rho * 4 / 3 * np.pi * radius**3, x=np.asarray(x, dtype=float),
        xu=np.asarray(x if xu is None else xu, dtype=float),
        v=np.zeros((n, 3)) if v is None else np.asarray(v, dtype=float), contacts=contacts,
    )


def lammps_env() -> dict[str, str] | None:
    lmp = VENV / "bin" / "lmp"
    if not lmp.exists() and shutil.which("lmp") is None:
        return None
    env = dict(os.environ)
    env["LD_LIBRARY_PATH"] = f"{VENV / 'lib'}:{env.get('LD_LIBRARY_PATH', '')}"
    return env


def ar1(rng: np.random.Generator, phi: float, n: int, mu: float = 1.0) -> np.ndarray:
    """Stationary AR(1) ``x_{t+1} = phi x_t + eps`` around ``mu``: ``tau_int = (1+phi)/(1-phi)``."""
    burn = int(20 / (1 - phi)) + 10
    e = rng.normal(0.0, 1.0, n + burn)
    return mu + lfilter([1.0], [1.0, -phi], e)[burn:]
