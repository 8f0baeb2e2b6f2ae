"""Result containers: arrays with coordinates and units, saved in the segflow HDF5 layout."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from segflow.h5io import Dataset, write_h5

FloatArray = NDArray[np.float64]


@dataclass
class SegregationResult:
    """Concentration history.

    Attributes
    ----------
    coords
        Cell-centre coordinates by axis name (``{"z": (N,)}`` or ``{"x": (nx,), "z": (nz,)}``,
        ``{"r":..., "z":...}``).
    t : (n_t,) ndarray
        Output times.
    c : ndarray
        Large-grain concentration, shape ``(n_t, *grid shape)`` (``(n_t, n_species, N)`` for
        polydisperse runs).
    units
        Units of the coordinates and of ``t`` (default ``"s"``).
    """

    coords: dict[str, FloatArray]
    t: FloatArray
    c: FloatArray
    units: dict[str, str] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)
    extra: dict[str, tuple[FloatArray, str, str]] = field(default_factory=dict)

    @property
    def z(self) -> FloatArray:
        return self.coords["z"]

    def to_hdf5(self, path: str | os.PathLike[str], provenance: dict[str, Any]) -> Path:
        """Write ``coords/*``, ``t`` and ``c`` (+ extra fields) with units to ``path``."""
        coords = {
            k: Dataset(v, self.units.get(k, "m"), f"cell-centre coordinate {k}")
            for k, v in self.coords.items()
        }
        data: dict[str, Any] = {
            "coords": coords,
            "t": Dataset(self.t, self.units.get("t", "s"), "output times"),
            "c": Dataset(self.c, "1", "large-grain concentration, shape (n_t, *grid)"),
        }
        for k, (arr, unit, desc) in self.extra.items():
            data[k] = Dataset(arr, unit, desc)
        attrs = {"solver": "continuum.segregation", **dict(self.meta.items())}
        return write_h5(path, data, kind="continuum", provenance=provenance, attrs=attrs)


@dataclass
class FlowResult:
    """A steady (or one-time) flow solution.

    ``fields`` maps a name to ``(array, units, description)``; arrays have the grid shape.
    """

    coords: dict[str, FloatArray]
    fields: dict[str, tuple[FloatArray, str, str]]
    units: dict[str, str] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)

    def __getattr__(self, name: str) -> FloatArray:
        f = self.__dict__.get("fields", {})
        if name in f:
            return f[name][0]
        c = self.__dict__.get("coords", {})
        if name in c:
            return c[name]
        raise AttributeError(name)

    def to_hdf5(self, path: str | os.PathLike[str], provenance: dict[str, Any]) -> Path:
        coords = {
            k: Dataset(v, self.units.get(k, "m"), f"cell-centre coordinate {k}")
            for k, v in self.coords.items()
        }
        data: dict[str, Any] = {"coords": coords}
        for k, (arr, unit, desc) in self.fields.items():
            data[k] = Dataset(arr, unit, desc)
        return write_h5(
            path,
            data,
            kind="continuum",
            provenance=provenance,
            attrs={
                "solver": "continuum.ngf",
                **{k: v for k, v in self.info.items() if isinstance(v, str | int | float)},
            },
        )
