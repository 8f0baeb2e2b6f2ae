"""Result containers: arrays with coordinates and units, saved in the segflow HDF5 layout.

Files (layout version 2): the coordinates (``z``, ``x``, ``r``, ``t``) are root datasets and
netCDF-4 dimension scales, attached to every array with those axes, so
``xarray.open_dataset(path, engine="h5netcdf")`` gives named coordinates with ``units``
(one vocabulary with the post-processing files, :func:`segflow.h5io.unit_table`; words such
as ``"length"`` are written in the unit system given by ``units_system``). Layout version 1
kept the coordinates in a ``coords`` group without scales.

Units are written in the system the solve was made in, as CF / UDUNITS strings
(:func:`_file_units`): ``units_system="si"`` (the default, since the solvers' default
constants ``G = 9.81`` and ``rho_s = 2500`` are SI) gives ``m``, ``s-1``, ``m s-1``,
``kg m-1 s-2`` (a pascal); ``"lj"`` the reduced units of a case (``sigma``, ``tau``);
``"1"`` a dimensionless solve (lengths in grain diameters, times in ``sqrt(d/g)``, stresses
in ``rho_s g d``): every dimensional field is labelled ``1`` and the root attribute
``units_scaled`` says so.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from segflow.h5io import UNIT_SYSTEMS, Dataset, unit_string, write_h5

FloatArray = NDArray[np.float64]

#: the labels the solvers give their fields (SI, for their default constants) -> the word of
#: the file vocabulary (:func:`segflow.h5io.unit_table`) they stand for
_SOLVER_WORDS = {"m": "length", "s": "time", "m/s": "velocity", "1/s": "rate", "Pa": "stress",
                 "m^2/s": "diffusivity", "m (x station)": "length"}
#: the systems a continuum file can be written in: those of the DEM files, and dimensionless
SYSTEMS = (*UNIT_SYSTEMS, "1")
#: what "1" means for a dimensional field of a dimensionless solve (root attribute)
SCALED = "dimensionless: lengths in d, times in sqrt(d/g), stresses in rho_s g d"


def _file_units(data: dict[str, Any], system: str | None) -> tuple[dict[str, Any], str | None,
                                                                    dict[str, str]]:
    """``data`` with each unit label written in ``system`` (module docstring); the system
    to hand to :func:`write_h5` (None for a dimensionless file) and extra root attributes."""
    system = "si" if system is None else system
    if system not in SYSTEMS:
        raise ValueError(f"units_system={system!r}; allowed {', '.join(SYSTEMS)}")
    out = {}
    for k, ds in data.items():
        word = _SOLVER_WORDS.get(ds.units, ds.units)
        unit = "1" if system == "1" else unit_string(word, system)
        out[k] = Dataset(ds.data, unit, ds.description, dims=ds.dims)
    if system == "1":
        return out, None, {"units_scaled": SCALED}
    return out, system, {}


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

    def to_hdf5(self, path: str | os.PathLike[str], provenance: dict[str, Any], *,
                units_system: str | None = None) -> Path:
        """Write the coordinates, ``t`` and ``c`` (+ extra fields) with units and dimension
        scales to ``path``, units in ``units_system`` (``"si"``, ``"lj"`` or ``"1"``; see the
        module docstring)."""
        coords = dict(self.coords)
        coords.setdefault("t", self.t)
        data = _coordinate_datasets(coords, self.units, {"t": "output times"})
        space = tuple(k for k in self.coords if k != "t")
        c = np.asarray(self.c)
        cdims = ("t", *space) if c.ndim == 1 + len(space) else ("t", "species", *space)
        data["c"] = Dataset(c, "1", "large-grain concentration, shape (n_t, *grid)",
                            dims=cdims)
        for k, (arr, unit, desc) in self.extra.items():
            data[k] = Dataset(arr, unit, desc, dims=_infer_dims(arr, coords))
        data, system, scaled = _file_units(data, units_system)
        attrs = {"solver": "continuum.segregation", **dict(self.meta.items()), **scaled}
        return write_h5(path, data, kind="continuum", provenance=provenance, attrs=attrs,
                        units_system=system)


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

    def to_hdf5(self, path: str | os.PathLike[str], provenance: dict[str, Any], *,
                units_system: str | None = None) -> Path:
        """Write the coordinates and fields with units and dimension scales, units in
        ``units_system`` (``"si"``, ``"lj"`` or ``"1"``; module docstring)."""
        data = _coordinate_datasets(self.coords, self.units, {"t": "output times"})
        # face coordinates (e.g. ``z_faces``) are coordinates of the face-centred fields
        faces = {k: np.asarray(arr) for k, (arr, _, _) in self.fields.items()
                 if k.endswith("_faces") and k[:-6] in self.coords and np.ndim(arr) == 1}
        for k, (arr, unit, desc) in self.fields.items():
            if k in faces:
                data[k] = Dataset(arr, unit, desc, dims=(k,))
                continue
            dims = _infer_dims(arr, self.coords)
            if dims is None and np.ndim(arr) == 1:
                dims = next(((f,) for f, c in faces.items() if c.size == np.size(arr)), None)
            data[k] = Dataset(arr, unit, desc, dims=dims)
        data, system, scaled = _file_units(data, units_system)
        return write_h5(
            path,
            data,
            kind="continuum",
            provenance=provenance,
            units_system=system,
            attrs={
                "solver": "continuum.ngf",
                **{k: v for k, v in self.info.items() if isinstance(v, str | int | float)},
                **scaled,
            },
        )


def _coordinate_datasets(coords: dict[str, Any], units: dict[str, str],
                         desc: dict[str, str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in coords.items():
        unit = units.get(k, "s" if k == "t" else "m")
        out[k] = Dataset(np.asarray(v), unit, desc.get(k, f"cell-centre coordinate {k}"),
                         dims=(k,))
    return out


def _infer_dims(arr: Any, coords: dict[str, Any]) -> tuple[str, ...] | None:
    """Dimension names of a field: the grid's coordinates in order, with ``t`` leading
    when the array has a time axis; ``None`` (no scales) when the shape fits neither."""
    shape = np.shape(arr)
    space = [k for k in coords if k != "t"]
    options = [space, list(coords)]
    if "t" in coords:
        options.insert(0, ["t", *space])
    for names in options:
        if len(names) == len(shape) and all(
            np.size(coords[k]) == n for k, n in zip(names, shape, strict=True)
        ):
            return tuple(names)
    return None
