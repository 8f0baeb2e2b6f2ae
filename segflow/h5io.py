"""The project's HDF5 layout, shared by DEM fields, measurements and continuum solutions.

A file explains itself:

* root attribute ``provenance``: JSON from :func:`segflow.provenance.provenance` (case
  description, engine and its version, software versions, inputs);
* root attribute ``segflow_layout``: the layout version (``"2"``; version 1 had no dimension
  scales, ``^``-style unit strings and, in 2D profiles, the depth axis ``y`` stored as ``z``);
* root attribute ``kind``: what the file holds (``"fields"``, ``"measurements"``,
  ``"continuum"``, ``"calibration"``...);
* every dataset has attributes ``units`` (a CF / UDUNITS-style string from one vocabulary,
  :func:`unit_table`; ``"1"`` for dimensionless) and ``description``;
* datasets name their axes (``Dataset.dims``): coordinates are HDF5 dimension scales
  attached to the data (netCDF-4 conventions), so xarray (``engine="h5netcdf"``), netCDF
  tools and ParaView (through the XDMF file of :func:`write_xdmf`) see named axes.

Files are written atomically: to a temporary file in the same folder, flushed, fsynced, then
renamed over the final name, so no half-written file is ever left under the final name. They
get the permissions of any file the user creates (``0666`` less the umask), not ``mkstemp``'s
private ``0600``. A writer killed before the rename leaves its hidden temporary file
(``.NAME.PID-XXXXXXXX.tmp``); the next write of ``NAME`` removes such leftovers
(:func:`stale_temporaries`): only files of exactly that pattern, last modified before the
writing process started, whose writer is no longer running on this host (or that have not
changed for an hour, for writers on other hosts of a shared file system).
"""

from __future__ import annotations

import json
import os
import re
import tempfile
import time
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from segflow.provenance import to_json

LAYOUT_VERSION = "2"   # 2: dimension scales, CF-style units, coordinates named by axis


@dataclass(frozen=True)
class Dataset:
    """An array with its units and a one-line description.

    ``dims`` names the array's axes (netCDF dimensions). A 1D dataset named like its only
    dimension is that dimension's coordinate: :func:`write_h5` makes it an HDF5 dimension
    scale and attaches it to every dataset of its group (and subgroups) with that dimension,
    so ``xarray.open_dataset(path, engine="h5netcdf", group=...)`` shows named coordinates.
    A dimension without a coordinate gets a bare netCDF dimension (no values).
    ``units`` may be a concrete unit string or a word of the unit vocabulary
    (:func:`unit_table`: ``"length"``, ``"velocity"``, ``"length/time"``...), which the
    writer turns into the file's unit system.
    """

    data: Any
    units: str
    description: str
    dims: tuple[str, ...] | None = None


# ---------------------------------------------------------------------------- units
UNIT_SYSTEMS = ("si", "lj")
_BASE = {"si": ("m", "s", "kg"), "lj": ("sigma", "tau", "m_lj")}
_WORDS = {
    # word: exponents of (length, time, mass); "D" in a length exponent is the dimension
    "1": (0, 0, 0), "length": (1, 0, 0), "time": (0, 1, 0), "mass": (0, 0, 1),
    "velocity": (1, -1, 0), "rate": (0, -1, 0), "acceleration": (1, -2, 0),
    "area": (2, 0, 0), "diffusivity": (2, -1, 0), "force": (1, -2, 1),
    "energy": (2, -2, 1), "angular_velocity": (0, -1, 0),
    "volume": ("D", 0, 0), "density": ("-D", 0, 1), "number_density": ("-D", 0, 0),
    "stress": ("2-D", -2, 1),
}
_ALIASES = {"length/time": "velocity", "1/time": "rate", "length^2/time": "diffusivity",
            "length/time^2": "acceleration", "length^2": "area", "dimensionless": "1"}


def _power(symbol: str, e: int) -> str:
    return "" if e == 0 else symbol if e == 1 else f"{symbol}{e}"


def unit_table(units: str, dimension: int = 3) -> dict[str, str]:
    """The one unit vocabulary of segflow's files: word -> unit string.

    Unit strings are CF / UDUNITS products of base symbols with integer exponents
    (``"kg m-1 s-2"``, ``"m s-1"``; ``"1"`` for dimensionless). ``units="si"``: metre,
    second, kilogram; ``"lj"``: the reduced (Lennard-Jones style) units of the case,
    ``sigma`` (length), ``tau`` (time), ``m_lj`` (mass), which UDUNITS does not know.
    ``dimension`` (2 or 3) sets volumes, densities and stresses (force per length in 2D).
    """
    if units not in _BASE:
        raise ValueError(f"units={units!r}; allowed {UNIT_SYSTEMS}")
    if dimension not in (2, 3):
        raise ValueError(f"dimension={dimension!r}; allowed 2, 3")
    L, T, M = _BASE[units]
    out = {}
    for word, (el, et, em) in _WORDS.items():
        if isinstance(el, str):
            el = {"D": dimension, "-D": -dimension, "2-D": 2 - dimension}[el]
        parts = [p for p in (_power(M, em), _power(L, el), _power(T, et)) if p]
        out[word] = " ".join(parts) or "1"
    return out


def unit_string(units: str, system: str | None, dimension: int = 3) -> str:
    """``units`` in the file's system: a vocabulary word (or alias such as ``"length/time"``)
    becomes its unit string; any other string is returned unchanged."""
    if system is None:
        return units
    word = _ALIASES.get(units, units)
    table = unit_table(system, dimension)
    return table.get(word, units)


def _umask() -> int:
    """The process umask (read by setting it and putting it back)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


#: when this process started writing anything (a temporary file older than this is not ours)
_STARTED = time.time()
#: a temporary file that no writer touches for this long is stale whoever wrote it [s]
_ABANDONED_S = 3600.0


def _writer_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:       # exists, owned by someone else
        return True
    return True


def stale_temporaries(path: str | os.PathLike[str]) -> list[Path]:
    """Leftover temporary files of killed writers of ``path`` (see the module docstring).

    Matches only ``.NAME.PID-XXXXXXXX.tmp`` (the pattern :func:`atomic_path` creates, with
    ``mkstemp``'s eight random characters) and ``.NAME.XXXXXXXX.tmp`` (the same without the
    writer's pid); a match is stale when it was last modified before this process started
    and its writer is gone (pid not running here) or it has not changed for an hour.
    """
    final = Path(path)
    pattern = re.compile(rf"^\.{re.escape(final.name)}\.(?:(\d+)-)?[A-Za-z0-9_]{{8}}\.tmp$")
    out = []
    now = time.time()
    try:
        entries = list(os.scandir(final.parent))
    except OSError:
        return []
    for entry in entries:
        m = pattern.match(entry.name)
        if m is None or not entry.is_file(follow_symlinks=False):
            continue
        try:
            mtime = entry.stat(follow_symlinks=False).st_mtime
        except OSError:
            continue
        if mtime >= _STARTED:
            continue
        pid = None if m.group(1) is None else int(m.group(1))
        gone = pid is not None and pid != os.getpid() and not _writer_alive(pid)
        if gone or now - mtime > _ABANDONED_S:
            out.append(Path(entry.path))
    return out


@contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` only on success.

    Leftovers of killed earlier writers of ``path`` (:func:`stale_temporaries`) are removed
    first."""
    final = Path(path)
    final.parent.mkdir(parents=True, exist_ok=True)
    for old in stale_temporaries(final):
        old.unlink(missing_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{final.name}.{os.getpid()}-", suffix=".tmp",
                               dir=final.parent)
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


def _write_group(group: h5py.Group, items: Mapping[str, Any], system: str | None = None,
                 dimension: int = 3) -> None:
    for name, item in items.items():
        if isinstance(item, Dataset):
            data = np.asarray(item.data)
            if data.dtype.kind == "U":
                data = data.astype(h5py.string_dtype())
            ds = group.create_dataset(name, data=data)
            ds.attrs["units"] = unit_string(item.units, system, dimension)
            ds.attrs["description"] = item.description
        elif isinstance(item, Mapping):
            _write_group(group.create_group(name), item, system, dimension)
        else:
            raise TypeError(
                f"HDF5 item {name!r} must be a segflow.h5io.Dataset or a mapping of them, "
                f"got {type(item).__name__}"
            )


_BARE = "This is a netCDF dimension but not a netCDF variable."


def _attach_scales(group: h5py.Group, items: Mapping[str, Any],
                   scales: dict[str, h5py.Dataset] | None = None) -> None:
    """Dimension scales for the ``dims`` of the group's datasets (see :class:`Dataset`)."""
    scales = dict(scales or {})
    for name, item in items.items():      # this group's coordinates
        if isinstance(item, Dataset) and item.dims == (name,):
            ds = group[name]
            if ds.ndim != 1:
                raise ValueError(f"coordinate {group.name}/{name} must be 1D")
            ds.make_scale(name)
            scales[name] = ds
    for name, item in items.items():
        if not (isinstance(item, Dataset) and item.dims):
            continue
        ds = group[name]
        if len(item.dims) != ds.ndim:
            raise ValueError(f"{group.name}/{name}: dims {item.dims} for an array of shape "
                             f"{ds.shape}")
        for axis, dim in enumerate(item.dims):
            if dim not in scales:      # a bare netCDF dimension without values
                bare = group.create_dataset(dim, shape=(ds.shape[axis],), dtype="f4")
                bare.make_scale(f"{_BARE}{ds.shape[axis]:10d}")
                scales[dim] = bare
            scale = scales[dim]
            if scale.shape[0] != ds.shape[axis]:
                raise ValueError(f"{group.name}/{name}: axis {axis} ({dim}) has length "
                                 f"{ds.shape[axis]}, the coordinate {scale.name} "
                                 f"{scale.shape[0]}")
            if ds.name != scale.name:
                ds.dims[axis].attach_scale(scale)
    for name, item in items.items():
        if isinstance(item, Mapping):
            _attach_scales(group[name], item, scales)


def write_h5(
    path: str | os.PathLike[str],
    datasets: Mapping[str, Any],
    *,
    kind: str,
    provenance: Mapping[str, Any],
    attrs: Mapping[str, Any] | None = None,
    units_system: str | None = None,
    dimension: int | None = None,
) -> Path:
    """Write datasets (nested mappings become groups) atomically with provenance.

    ``attrs`` are extra root attributes; non-scalar values are stored as JSON strings.
    ``units_system`` (``"si"``/``"lj"``; default the ``units_system`` entry of ``attrs``)
    turns vocabulary words in the datasets' units into unit strings (:func:`unit_table`)
    and is stored as the root attribute ``units_system``; ``dimension`` (default 3) sets
    densities and stresses. Datasets with ``dims`` get netCDF-4 dimension scales.
    """
    final = Path(path)
    system = units_system or (attrs or {}).get("units_system")
    if system is not None and system not in UNIT_SYSTEMS:
        raise ValueError(f"units_system={system!r}; allowed {UNIT_SYSTEMS}")
    dim = int(dimension or (attrs or {}).get("dimension", 3))
    with atomic_path(final) as tmp, h5py.File(tmp, "w") as fh:
        fh.attrs["segflow_layout"] = LAYOUT_VERSION
        fh.attrs["kind"] = kind
        fh.attrs["provenance"] = to_json(provenance)
        if system is not None:
            fh.attrs["units_system"] = system
        for key, value in (attrs or {}).items():
            if isinstance(value, str | int | float | np.integer | np.floating):
                fh.attrs[key] = value
            else:
                fh.attrs[key] = json.dumps(value, default=_default)
        _write_group(fh, datasets, system, dim)
        _attach_scales(fh, datasets)
    return final


def _default(obj: Any) -> Any:
    if hasattr(obj, "tolist"):
        return obj.tolist()
    raise TypeError(type(obj).__name__)


def read_provenance(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The provenance record of a segflow HDF5 file."""
    with h5py.File(path, "r") as fh:
        return json.loads(fh.attrs["provenance"])


# ---------------------------------------------------------------------------- XDMF
_XDMF_TYPES = {"f": "Float", "i": "Int", "u": "UInt"}


def _data_item(h5name: str, ds: h5py.Dataset) -> str:
    kind = _XDMF_TYPES[ds.dtype.kind]
    dims = " ".join(str(n) for n in ds.shape)
    return (f'<DataItem Dimensions="{dims}" NumberType="{kind}" '
            f'Precision="{ds.dtype.itemsize}" Format="HDF">{h5name}:{ds.name}</DataItem>')


def write_xdmf(h5_path: str | os.PathLike[str], *, group: str = "fields",
               nodes: str = "mesh_nodes", time: str = "t") -> Path:
    """An XDMF 3 file beside a field file (``<name>.xmf``) that ParaView / VisIt open.

    The mesh is the structured grid of the node coordinates ``<group>/<nodes>`` (shape
    ``(*node_shape, D)``, ``D = 2``: ``2DSMesh`` with ``XY``; ``3``: ``3DSMesh`` with
    ``XYZ``), one grid per entry of ``<group>/<time>`` in a temporal collection. Every
    dataset of the group shaped ``(n_t, *cell_shape)`` becomes a cell-centred scalar and every
    ``(n_t, *cell_shape, 3)`` a vector, read through a hyperslab of the HDF5 dataset (no data
    is copied). Returns the XDMF path.
    """
    h5_path = Path(h5_path)
    with h5py.File(h5_path, "r") as fh:
        g = fh[group]
        xyz = g[nodes]
        node_shape = xyz.shape[:-1]
        ndim = len(node_shape)
        if ndim not in (2, 3) or xyz.shape[-1] != ndim:
            raise ValueError(f"{group}/{nodes}: need node coordinates (*nodes, D) with D = 2 "
                             f"or 3 matching the grid rank, got shape {xyz.shape}")
        cells = tuple(n - 1 for n in node_shape)
        times = np.asarray(g[time][()], dtype=float)
        nt = times.size
        fields: list[tuple[str, str, h5py.Dataset]] = []
        for name in sorted(g):
            ds = g[name]
            if not isinstance(ds, h5py.Dataset) or ds.dtype.kind not in _XDMF_TYPES:
                continue
            if ds.shape == (nt, *cells):
                fields.append((name, "Scalar", ds))
            elif ds.shape == (nt, *cells, 3):
                fields.append((name, "Vector", ds))
        topo = f"{ndim}DSMesh"
        geo = "XY" if ndim == 2 else "XYZ"
        ndims = " ".join(map(str, node_shape))
        lines = ['<?xml version="1.0" ?>', '<Xdmf Version="3.0">', "  <Domain>",
                 f'    <Grid Name="{group}" GridType="Collection" CollectionType="Temporal">']
        fname = h5_path.name
        for k, tk in enumerate(times):
            lines += [f'      <Grid Name="t{k}" GridType="Uniform">',
                      f'        <Time Value="{tk:.17g}"/>',
                      f'        <Topology TopologyType="{topo}" Dimensions="{ndims}"/>',
                      f'        <Geometry GeometryType="{geo}">',
                      f"          {_data_item(fname, xyz)}",
                      "        </Geometry>"]
            for name, kind, ds in fields:
                rank = ds.ndim
                count = (1, *ds.shape[1:])
                sel = " ".join(str(n) for n in (k,) + (0,) * (rank - 1))
                sel += "  " + " ".join(["1"] * rank)
                sel += "  " + " ".join(map(str, count))
                out = " ".join(map(str, ds.shape[1:]))
                lines += [f'        <Attribute Name="{name}" AttributeType="{kind}" '
                          'Center="Cell">',
                          f'          <DataItem ItemType="HyperSlab" Dimensions="{out}" '
                          'Type="HyperSlab">',
                          f'            <DataItem Dimensions="3 {rank}" Format="XML">{sel}'
                          "</DataItem>",
                          f"            {_data_item(fname, ds)}",
                          "          </DataItem>",
                          "        </Attribute>"]
            lines.append("      </Grid>")
        lines += ["    </Grid>", "  </Domain>", "</Xdmf>", ""]
    out_path = h5_path.with_suffix(".xmf")
    write_text_atomic(out_path, "\n".join(lines))
    return out_path
