"""Reading a DEM case folder: ``case.json``, ``particles.dump``, ``contacts.dump``.

Two readers give the same :class:`~postprocess.frame.Frame` stream:

* ``reader="native"`` (default): a streaming LAMMPS text-dump parser (numpy's C text parser
  on each frame's block). Columns are found **by header name**; frames are streamed, so
  memory is proportional to one frame.
* ``reader="mdanalysis"``: MDAnalysis ``LAMMPSDUMP`` (``DumpReader`` with
  ``additional_columns``). MDAnalysis guesses masses as 1.0 and ignores the box tilt when it
  unwraps, and drops the box origin, so masses come from radius and density, positions from
  the dumped ``xu yu zu`` (LAMMPS includes ``ix*Lx + iy*xy + iz*xz``), and the box from the
  dump header (MDAnalysis issue #5138 on the tilt).

Masses: ``m = rho * pi * d^3 / 6`` (spheres); 2D cases whose ``case.json`` says
``"grain_shape": "disk"`` have disks, ``m = rho * pi * d^2 / 4`` per unit thickness (older 2D
folders carried sphere masses and are read as such). When the dump has a ``mass`` column it
must agree (rtol 1e-3).

Bad input raises :class:`DumpFormatError` naming the file (unreadable files and garbled gzip
streams included); a truncated *last* frame (a run killed while writing; for a gzipped dump
also a stream cut without its end marker) is reported with a :class:`TruncatedFrameWarning`
and skipped, in the particle dump and the contact dump alike (a contact dump cut in its last
frame drops that frame from the case, :class:`ContactStream`). NaN or inf in a frame is an
error naming the frame and the atom; a contact dump that ends earlier than that before the
particle dump is an error (the fields and measurements of a case must cover the same frames).
"""

from __future__ import annotations

import gzip
import io
import json
import re
import warnings
import zlib
from collections.abc import Callable, Iterator
from itertools import islice
from pathlib import Path
from typing import Any

import numpy as np

from postprocess.frame import (
    Box,
    CaseData,
    Contacts,
    Frame,
    Species,
    WallContacts,
    axis_index,
)
from segflow.case import Case, CaseError, Derived, load_and_derive
from segflow.cells import CELLS, Buoyancy, CellFacts, cell_type
from segflow.contract import CONTACT_ALIASES, CONTACT_COLUMNS

__all__ = [
    "DumpFormatError",
    "TruncatedFrameWarning",
    "iter_dump_blocks",
    "iter_frames",
    "read_case",
]

# the contract's column names and the raw LAMMPS names of segflow's contact dump command
# (segflow.contract: one place, exported in the case-folder schema)
_CONTACT_ALIASES = CONTACT_ALIASES
_CONTACT_REQUIRED = CONTACT_COLUMNS


class DumpFormatError(ValueError):
    """A dump or case file that cannot be read as the data contract says."""


class TruncatedFrameWarning(UserWarning):
    """The last frame of a dump is incomplete (the run was cut off); it was skipped."""


# --------------------------------------------------------------------------- case.json
def read_case(case_dir: str | Path) -> CaseData:
    """Read ``case.json`` of a DEM case folder.

    Returns a :class:`~postprocess.frame.CaseData` with the validated case description
    (:class:`segflow.case.Case`), its derived record (:func:`segflow.case.derive`) and the
    cell type, the species table, the cell's kind, dimension and typed geometry record,
    units, timestep, gravity, shear rate, flow/depth axes, the shear cell's buoyancy
    accelerations and the dump paths. A folder another tool wrote has no ``case`` key: its
    ``case`` and ``derived`` are ``None`` (the contract allows it; the fields need only the
    species, axes and cell facts). A ``case`` key must hold a valid case description. Reads
    the layout of older segflow versions too (``"cell": "chute2d"``; no buoyancy
    accelerations, which are then computed from the species table as the engine script did).
    Raises ``FileNotFoundError`` / :class:`DumpFormatError` naming the file and the key when
    something the contract requires is missing or malformed (the contract:
    :mod:`segflow.contract`, exported by ``segflow schema case-folder``).
    """
    case_dir = Path(case_dir)
    path = case_dir / "case.json"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no case.json in case folder {case_dir}")
    try:
        raw = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise DumpFormatError(f"{path}: not valid JSON ({exc})") from exc
    if not isinstance(raw, dict):
        raise DumpFormatError(f"{path}: a JSON object is required, got {type(raw).__name__}")
    for key in ("species", "dimension", "timestep"):
        if key not in raw:
            raise DumpFormatError(f"{path}: missing key {key!r} (data contract of segflow run)")
    species = _species_table(raw["species"], path)
    dim = raw["dimension"]
    if isinstance(dim, bool) or dim not in (2, 3):
        raise DumpFormatError(f"{path}: dimension={dim!r}; allowed 2 or 3")
    dim = int(dim)
    timestep = raw["timestep"]
    if isinstance(timestep, bool) or not isinstance(timestep, int | float) or not (
            0.0 < timestep < float("inf")):
        raise DumpFormatError(f"{path}: timestep={timestep!r}; a positive finite number "
                              "[time] is required")
    units = raw.get("units", "lj")
    if units not in ("si", "lj"):
        raise DumpFormatError(f"{path}: units={units!r}; allowed 'si', 'lj'")
    if raw.get("grain_shape") not in (None, "sphere", "disk"):
        raise DumpFormatError(f"{path}: grain_shape={raw['grain_shape']!r}; allowed 'sphere', "
                              "'disk'")
    for key in ("derived", "engine", "case"):
        if not isinstance(raw.get(key, {}), dict):
            raise DumpFormatError(f"{path}: {key}={raw[key]!r}; a JSON object is required")
    try:
        facts = CellFacts.from_case_json(raw)
    except (KeyError, TypeError, ValueError) as exc:
        raise DumpFormatError(f"{path}: cell facts unreadable ({exc})") from exc
    layout = "cell.kind" if isinstance(raw.get("cell"), dict) else "cell"  # contract layouts
    if "cell" in raw and facts.kind not in CELLS:
        raise DumpFormatError(f"{path}: {layout}={facts.kind!r}: unknown cell kind; allowed "
                              f"{', '.join(CELLS)} (or no 'cell' key for a generic box)")
    if layout == "cell.kind" and facts.dimension != dim:
        raise DumpFormatError(f"{path}: cell.dimension={facts.dimension!r} but "
                              f"dimension={dim}; they must agree")
    flow_axis = axis_index(facts.flow_axis, name=f"{path}: flow_axis")
    depth_axis = axis_index(facts.depth_axis, name=f"{path}: depth_axis")
    if flow_axis == depth_axis:
        raise DumpFormatError(f"{path}: flow_axis = depth_axis = {facts.flow_axis!r}; the "
                              "flow and depth axes must differ")
    derived = raw.get("derived", {})
    geometry = None
    if "geometry" in derived:
        try:
            geometry = cell_type(facts.kind).geometry_type.from_json(derived["geometry"])
        except (KeyError, TypeError) as exc:
            raise DumpFormatError(f"{path}: derived.geometry unreadable for cell kind "
                                  f"{facts.kind!r} ({exc})") from exc
    case, case_derived = _typed_case(raw, path)
    particles = case_dir / "particles.dump"
    contacts = case_dir / "contacts.dump"
    thermo = case_dir / "thermo.tsv"
    gdot = raw.get("shear_rate")
    return CaseData(
        path=case_dir, raw=raw, species=species, kind=facts.kind,
        dimension=dim, units=units, timestep=float(timestep),
        gravity=np.asarray(facts.gravity, dtype=float),
        shear_rate=None if gdot is None else float(gdot),
        flow_axis=flow_axis, depth_axis=depth_axis,
        engine=dict(raw.get("engine", {})),
        particles_path=particles,
        contacts_path=contacts if contacts.is_file() else None,
        thermo_path=thermo if thermo.is_file() else None,
        geometry=geometry,
        description=dict(raw.get("case", {})),
        buoyancy_acceleration=_buoyancy_acceleration(raw, case),
        disks=dim == 2 and raw.get("grain_shape") == "disk",
        case=case, derived=case_derived,
    )


def _typed_case(raw: dict[str, Any], path: Path) -> tuple[Case | None, Derived | None]:
    """The folder's validated case and derived record; ``(None, None)`` without a ``case``."""
    if raw.get("case") is None:
        return None, None
    try:
        return load_and_derive(raw["case"], warn=False)
    except CaseError as exc:
        why = "; ".join(line.strip() for line in str(exc).splitlines()[1:]) or str(exc)
        raise DumpFormatError(f"{path}: key 'case' is no valid segflow case description "
                              f"({why}); a folder of another tool leaves 'case' out") from None


def _species_table(rows: Any, path: Path) -> list[Species]:
    """The species table of case.json: a non-empty list, each type once, d and rho > 0."""
    if not isinstance(rows, list) or not rows:
        raise DumpFormatError(f"{path}: species={rows!r}: a non-empty list of species "
                              "entries is required")
    species = []
    for row in rows:
        try:
            sp = Species(
                type=int(row["type"]), name=str(row["name"]), diameter=float(row["diameter"]),
                density=float(row["density"]), frozen=bool(row.get("frozen", False)),
                rising=row.get("rising"),
            )
        except KeyError as exc:
            raise DumpFormatError(f"{path}: species entry {row} lacks {exc}") from exc
        except (TypeError, ValueError, AttributeError) as exc:
            raise DumpFormatError(f"{path}: species entry {row!r} unreadable ({exc})") from exc
        if sp.type < 1:
            raise DumpFormatError(f"{path}: species entry {row!r}: type={sp.type}; atom types "
                                  "are 1 or more")
        for key in ("diameter", "density"):
            value = getattr(sp, key)
            if not 0.0 < value < float("inf"):
                raise DumpFormatError(f"{path}: species type {sp.type}: {key}={value!r}; a "
                                      "positive finite number is required")
        species.append(sp)
    types = [s.type for s in species]
    if len(set(types)) != len(types):
        raise DumpFormatError(f"{path}: species: atom types {types} repeat; give each type "
                              "once")
    return species


def _buoyancy_acceleration(raw: dict[str, Any], case: Case | None) -> dict[str, float] | None:
    """The shear cell's applied buoyancy per species (``None`` in cells without one); older
    folders lack it: recompute it from the species table and the case's ``cell.buoyancy``."""
    got = raw.get("derived", {}).get("buoyancy_acceleration")
    if isinstance(got, dict):
        return {str(k): float(v) for k, v in got.items()}
    b = getattr(case.cell, "buoyancy", None) if case is not None else None
    if b is None:
        return None
    try:
        rows = {s["name"]: s for s in raw["species"] if not s.get("frozen")}
        mass = {k: s["count"] * s["density"] * s["diameter"] ** 3 for k, s in rows.items()}
        rising = next(k for k, s in rows.items() if s.get("rising"))
        falling = next(k for k in rows if k != rising)
    except (KeyError, StopIteration, TypeError):
        return None
    total = mass[rising] + mass[falling]
    return Buoyancy.from_masses(b, rising, mass[rising] / total, mass[rising],
                                mass[falling]).acceleration


# --------------------------------------------------------------------------- raw dump blocks
def iter_dump_blocks(
    path: str | Path, *, select: Any = None,
    on_truncated: Callable[[int], None] | None = None,
) -> Iterator[tuple[int, np.ndarray, str, list[str], np.ndarray | None]]:
    """Stream the frames of a LAMMPS text dump (``dump custom`` or ``dump local``).

    Yields ``(step, bounds (3, 2|3), box_flags, columns, data (n, ncol) | None)``.
    ``select(k) -> bool`` decides, by frame index ``k``, whether the block is parsed
    (unselected blocks are skipped without conversion and yield ``data=None``).
    Gzip-compressed dumps are recognised by their content (the gzip magic bytes), whatever
    the file is called. A truncated last frame (a run killed while writing; for a gzipped
    dump also a compressed stream that ends without its end marker) gives a
    :class:`TruncatedFrameWarning`, calls ``on_truncated(k)`` with its frame index and ends
    the stream; a truncated frame followed by more data raises :class:`DumpFormatError`, as
    does a file that cannot be read or decompressed (one line naming the file).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: dump file not found")
    k = cut = -1
    try:
        with _open_dump(path) as fh:
            while True:
                cut = k + 1            # the frame a cut here would fall in
                line = fh.readline()
                if not line:
                    return
                if not line.strip():
                    continue
                if line.startswith((b"ITEM: UNITS", b"ITEM: TIME\n", b"ITEM: TIME\r")):
                    fh.readline()          # dump_modify units/time yes: one value line each
                    continue
                k += 1
                if not line.startswith(b"ITEM: TIMESTEP"):
                    raise DumpFormatError(f"{path}: frame {k}: expected 'ITEM: TIMESTEP', got "
                                          f"{line[:60]!r}")
                head = [fh.readline() for _ in range(8)]
                if not head[-1] or not head[-1].endswith(b"\n"):
                    _truncated(path, k, "header", fh, on_truncated)
                    return
                step, n, bounds, flags, columns = _header(path, k, head)
                lines = list(islice(fh, n))
                complete = len(lines) == n and (n == 0 or lines[-1].endswith(b"\n"))
                if not complete or any(ln.startswith(b"ITEM:") for ln in lines[-1:]):
                    bad = next((m for m, ln in enumerate(lines) if ln.startswith(b"ITEM:")),
                               None)
                    if bad is not None:
                        raise DumpFormatError(
                            f"{path}: frame {k} (step {step}) has {bad} of {n} lines before "
                            "the next frame: truncated frame inside the file")
                    _truncated(path, k, f"step {step}: {len(lines)} of {n} lines", fh,
                               on_truncated)
                    return
                if select is not None and not select(k):
                    yield step, bounds, flags, columns, None
                    continue
                data = _block_data(path, k, step, n, columns, lines)
                yield step, bounds, flags, columns, data
    except EOFError:
        # gzip stream without its end marker: the writer was killed; frames before the cut
        # were read whole, the one being read is the cut last frame
        warnings.warn(f"{path}: the compressed stream ends early (the file was cut while "
                      f"being written); frame {cut}, the cut one, was skipped",
                      TruncatedFrameWarning, stacklevel=2)
        if on_truncated is not None:
            on_truncated(cut)
    except (OSError, zlib.error) as exc:
        why = getattr(exc, "strerror", None) or str(exc)
        raise DumpFormatError(f"{path}: cannot be read ({why})") from None


def _open_dump(path: Path) -> Any:
    """The dump opened for reading bytes: through gzip when it starts with gzip's magic."""
    with open(path, "rb") as fh:
        magic = fh.read(2)
    return gzip.open(path, "rb") if magic == b"\x1f\x8b" else open(path, "rb")


def _header(path: Path, k: int, head: list[bytes]
            ) -> tuple[int, int, np.ndarray, str, list[str]]:
    """``(step, n, bounds, box flags, columns)`` of a frame's eight header lines."""
    try:
        step = int(head[0])
        n = int(head[2])
        box_item = head[3].decode().split()
        bounds = np.array([[float(t) for t in h.split()] for h in head[4:7]])
    except (ValueError, UnicodeDecodeError) as exc:
        raise DumpFormatError(f"{path}: frame {k}: unreadable header ({exc})") from None
    if not head[1].startswith(b"ITEM: NUMBER OF") or head[3][:15] != b"ITEM: BOX BOUND":
        raise DumpFormatError(f"{path}: frame {k} (step {step}): malformed header")
    if n < 0 or bounds.shape[0] != 3 or bounds.shape[1] not in (2, 3):
        raise DumpFormatError(f"{path}: frame {k} (step {step}): malformed header")
    flags = " ".join(t for t in box_item[3:] if t not in ("xy", "xz", "yz"))
    try:
        cols_item = head[7].decode().split()
    except UnicodeDecodeError as exc:
        raise DumpFormatError(f"{path}: frame {k}: unreadable header ({exc})") from None
    if len(cols_item) < 3 or cols_item[0] != "ITEM:":
        raise DumpFormatError(f"{path}: frame {k} (step {step}): no column header")
    return step, n, bounds, flags, cols_item[2:]


def _block_data(path: Path, k: int, step: int, n: int, columns: list[str],
                lines: list[bytes]) -> np.ndarray:
    """The numbers of a frame's ``n`` lines, checked for shape and finiteness."""
    if n == 0:
        data = np.empty((0, len(columns)))
    else:
        try:
            data = np.loadtxt(io.BytesIO(b"".join(lines)), ndmin=2)
        except ValueError as exc:
            raise DumpFormatError(
                f"{path}: frame {k} (step {step}): bad numbers or a truncated line "
                f"({exc})") from None
    if data.shape != (n, len(columns)):
        raise DumpFormatError(
            f"{path}: frame {k} (step {step}): data shape {data.shape}, expected "
            f"({n}, {len(columns)}) from the header {columns}")
    _check_finite(path, k, step, columns, data)
    return data


def _check_finite(path: Path, k: int, step: int, columns: list[str], data: np.ndarray) -> None:
    """NaN or inf anywhere in a frame is an error naming the frame, the atom and the column."""
    ok = np.isfinite(data)
    if ok.all():
        return
    row, col = (int(i) for i in np.argwhere(~ok)[0])
    if "id" in columns:
        who = f"atom id {data[row, columns.index('id')]:.0f}"
    elif "id1" in columns and "id2" in columns:
        who = (f"contact of atoms {data[row, columns.index('id1')]:.0f} and "
               f"{data[row, columns.index('id2')]:.0f}")
    else:
        who = f"entry {row}"
    raise DumpFormatError(
        f"{path}: frame {k} (step {step}): {who} has {columns[col]} = {data[row, col]} "
        f"({int((~ok).any(axis=1).sum())} of {data.shape[0]} rows not finite); the run blew "
        "up or the dump is corrupt")


def _truncated(path: Path, k: int, what: str, fh: Any,
               on_truncated: Callable[[int], None] | None) -> None:
    try:
        rest = fh.read(1 << 16)
    except EOFError:      # a gzip stream cut inside its last frame: nothing follows
        rest = b""
    if b"ITEM: TIMESTEP" in rest:
        raise DumpFormatError(f"{path}: frame {k} incomplete ({what}) but followed by more "
                              "frames: corrupt dump")
    warnings.warn(f"{path}: last frame {k} is truncated ({what}); it was skipped",
                  TruncatedFrameWarning, stacklevel=4)
    if on_truncated is not None:
        on_truncated(k)


def _box(bounds: np.ndarray, flags: str, case: CaseData, path: Path) -> Box:
    triclinic = bounds.shape[1] == 3
    parts = flags.split()
    if len(parts) != 3:
        raise DumpFormatError(f"{path}: box flags {flags!r}: expected three boundary flags")
    periodic = tuple(p == "pp" for p in parts)
    box = Box.from_lammps_bounds(bounds, triclinic=triclinic,
                                 periodic=periodic,  # type: ignore[arg-type]
                                 dimension=case.dimension)
    if case.shear_rate:   # a Lees-Edwards box: its case.json records the imposed shear rate
        g = case.depth_axis
        box.image_velocity[g, case.flow_axis] = case.shear_rate * box.lengths[g]
    return box


def _col(columns: list[str], names: tuple[str, ...], path: Path, *, required: bool = True
         ) -> list[int] | None:
    idx = {c: k for k, c in enumerate(columns)}
    missing = [c for c in names if c not in idx]
    if missing:
        if required:
            raise DumpFormatError(f"{path}: missing columns {missing}; header has {columns}")
        return None
    return [idx[c] for c in names]


def _species_maps(case: CaseData, types: np.ndarray, path: Path) -> tuple[np.ndarray, np.ndarray]:
    table = {s.type: s for s in case.species}
    unknown = sorted({int(t) for t in np.unique(types)} - set(table))
    if unknown:
        raise DumpFormatError(f"{path}: atom types {unknown} not in the species table of "
                              f"{case.source} (types {sorted(table)})")
    lut_species = np.full(max(table) + 1, -1, dtype=np.int64)
    lut_density = np.zeros(max(table) + 1)
    for k, s in enumerate(case.flowing):
        lut_species[s.type] = k
    for s in case.species:
        lut_density[s.type] = s.density
    t = types.astype(np.int64)
    return lut_species[t], lut_density[t]


def _frame_from_block(case: CaseData, path: Path, step: int, bounds: np.ndarray, flags: str,
                      columns: list[str], data: np.ndarray) -> Frame:
    box = _box(bounds, flags, case, path)
    c_id, c_type, c_rad = _col(columns, ("id", "type", "radius"), path)  # type: ignore[misc]
    vcols = _col(columns, ("vx", "vy", "vz"), path)
    order = np.argsort(data[:, c_id], kind="stable")
    data = data[order]
    ids = data[:, c_id].astype(np.int64)
    types = data[:, c_type].astype(np.int64)
    radius = data[:, c_rad].copy()
    species, density = _species_maps(case, types, path)
    if case.disks:
        mass, formula = density * np.pi * radius**2, "rho*pi*d^2/4 (disks)"
    else:
        mass, formula = density * (4.0 / 3.0) * np.pi * radius**3, "rho*pi*d^3/6"
    mcol = _col(columns, ("mass",), path, required=False)
    if mcol is not None:
        dumped = data[:, mcol[0]]
        bad = ~np.isclose(dumped, mass, rtol=1e-3, atol=0.0)
        if np.any(bad):
            k = int(np.flatnonzero(bad)[0])
            raise DumpFormatError(
                f"{path}: step {step}: atom {ids[k]} (type {types[k]}) has dumped mass "
                f"{dumped[k]:g} but {formula} = {mass[k]:g} from {case.source}; fix the species "
                "density or the LAMMPS 'set density' / 'set density/disc'")
    xw = _col(columns, ("x", "y", "z"), path, required=False)
    xun = _col(columns, ("xu", "yu", "zu"), path, required=False)
    img = _col(columns, ("ix", "iy", "iz"), path, required=False)
    if xw is None and xun is None:
        raise DumpFormatError(f"{path}: no positions: need 'x y z' and/or 'xu yu zu'; "
                              f"header has {columns}")
    x = data[:, xw] if xw is not None else box.wrap(data[:, xun])
    if xun is not None:
        xu = data[:, xun]
    elif img is not None:
        # LAMMPS unwrapping with the tilt (ignored by MDAnalysis: MDAnalysis issue #5138)
        xu = x + data[:, img] @ box.h.T
    else:
        xu = x.copy()
    ocols = _col(columns, ("omegax", "omegay", "omegaz"), path, required=False)
    fcols = _col(columns, ("fx", "fy", "fz"), path, required=False)
    walls = {}
    for name in _wall_names(columns):
        wc = _col(columns, tuple(f"{name}_{s}" for s in ("fx", "fy", "fz", "cx", "cy", "cz")),
                  path)
        fw = data[:, wc[:3]]
        touching = np.flatnonzero(np.any(fw != 0.0, axis=1))
        walls[name] = WallContacts(name=name, index=touching, force=fw[touching],
                                   point=data[touching][:, wc[3:]])
    return Frame(
        step=step, time=step * case.timestep, box=box, ids=ids, types=types, species=species,
        radius=radius, mass=mass, x=np.ascontiguousarray(x), xu=np.ascontiguousarray(xu),
        v=np.ascontiguousarray(data[:, vcols]),
        omega=None if ocols is None else data[:, ocols],
        f=None if fcols is None else data[:, fcols],
        walls=walls,
    )


_WALL_RE = re.compile(r"^(\w+)_fx$")


def _wall_names(columns: list[str]) -> list[str]:
    return [m.group(1) for c in columns if (m := _WALL_RE.match(c))]


def _contacts_from_block(frame: Frame, path: Path, step: int, columns: list[str],
                         data: np.ndarray) -> Contacts:
    columns = [_CONTACT_ALIASES.get(c, c) for c in columns]
    cols = _col(columns, _CONTACT_REQUIRED, path)
    d = data[:, cols]
    id1 = d[:, 0].astype(np.int64)
    id2 = d[:, 1].astype(np.int64)
    # newton off + several MPI ranks can list a pair twice: keep one
    lo, hi = np.minimum(id1, id2), np.maximum(id1, id2)
    key = lo * (int(frame.ids.max()) + 1) + hi
    _, first = np.unique(key, return_index=True)
    if first.size != key.size:
        first.sort()
        d, id1, id2 = d[first], id1[first], id2[first]
    i = np.searchsorted(frame.ids, id1)
    j = np.searchsorted(frame.ids, id2)
    i = np.clip(i, 0, frame.n - 1)
    j = np.clip(j, 0, frame.n - 1)
    bad = (frame.ids[i] != id1) | (frame.ids[j] != id2)
    if np.any(bad):
        k = int(np.flatnonzero(bad)[0])
        raise DumpFormatError(f"{path}: step {step}: contact between atom ids {id1[k]} and "
                              f"{id2[k]} that are not in the particle dump")
    return Contacts(i=i, j=j, fn=d[:, 2:5], ft=d[:, 5:8], b=d[:, 8:11])


# --------------------------------------------------------------------------- frames
class ContactStream:
    """The blocks of a contact dump, read alongside the particle dump's frames.

    A run killed while writing leaves its last frame cut in one dump or the other. A
    particle dump cut there loses that frame (:func:`iter_dump_blocks`); a contact dump cut
    there loses the same frame from the case: :meth:`last_frame_cut` drops the particle
    frame with a :class:`TruncatedFrameWarning`, so one accident has one answer. A contact
    dump that ends earlier than that (whole frames missing) stays an error.
    """

    def __init__(self, path: Path, select: Callable[[int], bool]) -> None:
        self.path = path
        self.cut: int | None = None
        self._blocks = iter_dump_blocks(path, select=select, on_truncated=self._on_cut)

    def _on_cut(self, k: int) -> None:
        self.cut = k

    def next(self) -> tuple[int, np.ndarray, str, list[str], np.ndarray | None] | None:
        return next(self._blocks, None)

    def last_frame_cut(self, k: int, ppath: Path, pblocks: Iterator[Any]) -> bool:
        """True when particle frame ``k`` has no contact frame only because the contact
        dump's last frame ``k`` is cut and ``k`` is the particle dump's last frame too
        (consumes the particle stream's next block to find out)."""
        if self.cut != k or next(pblocks, None) is not None:
            return False
        warnings.warn(f"{ppath}: frame {k} skipped: the contact dump {self.path} is cut "
                      "inside this last frame (a run killed while writing), so the case "
                      "ends one frame earlier in both dumps", TruncatedFrameWarning,
                      stacklevel=3)
        return True


def frame_selector(start: int, stop: int | None, step: int) -> Callable[[int], bool]:
    """The test ``select(k)`` for frame index ``k`` of ``range(start, stop, step)`` (``stop``
    None: to the end); raises ``ValueError`` for a selection that is not such a range."""
    if step < 1 or start < 0 or (stop is not None and stop < start):
        raise ValueError(f"frame selection start={start}, stop={stop}, step={step}: need "
                         "start >= 0, stop >= start (or None), step >= 1")

    def select(k: int) -> bool:
        return k >= start and (stop is None or k < stop) and (k - start) % step == 0

    return select


def iter_frames(
    case_dir: str | Path | CaseData,
    start: int = 0,
    stop: int | None = None,
    step: int = 1,
    *,
    contacts: bool = True,
    reader: str = "native",
) -> Iterator[Frame]:
    """Stream the frames ``start:stop:step`` of a case folder as :class:`Frame` objects.

    Contacts (``contacts.dump``, matched by timestep) and wall contacts (``*_fx ... *_cz``
    particle columns) are attached when present. The atom count must stay constant (a change
    raises :class:`DumpFormatError` naming the file and step). ``reader="mdanalysis"`` reads
    the particle dump through MDAnalysis instead (slower; see the module docstring).
    """
    case = case_dir if isinstance(case_dir, CaseData) else read_case(case_dir)
    select = frame_selector(start, stop, step)
    ppath = case.particles_path
    if reader == "native":
        pblocks = iter_dump_blocks(ppath, select=select)
    elif reader == "mdanalysis":
        pblocks = _mda_blocks(ppath, select)
    else:
        raise ValueError(f"reader={reader!r}; allowed 'native', 'mdanalysis'")
    cpath = case.contacts_path if contacts else None
    cblocks = ContactStream(cpath, select) if cpath is not None else None
    for _, tstep, bounds, flags, columns, data, cblock in paired_blocks(ppath, pblocks, cblocks,
                                                                        stop):
        frame = _frame_from_block(case, ppath, tstep, bounds, flags, columns, data)
        if cblock is not None:
            assert cpath is not None
            _, _, _, ccols, cdata = cblock
            frame.contacts = _contacts_from_block(frame, cpath, tstep, ccols, cdata)
        yield frame


#: a dump block: ``(step, bounds, box flags, columns, data or None)``
Block = tuple[int, np.ndarray, str, list[str], "np.ndarray | None"]


def paired_blocks(ppath: Path, pblocks: Iterator[Block], cblocks: ContactStream | None,
                  stop: int | None
                  ) -> Iterator[tuple[int, int, np.ndarray, str, list[str], np.ndarray,
                                      Block | None]]:
    """The selected blocks of a particle dump with their contact blocks, frame for frame:
    ``(k, step, bounds, flags, columns, data, contact block or None)``.

    Ends at frame ``stop``, or where a contact dump cut inside the particle dump's last frame
    ends both (:meth:`ContactStream.last_frame_cut`). The atom count must stay constant; a
    contact dump that ends before the particle dump (the fields and measurements of a case
    must cover the same frames) or holds other steps is an error naming both files.
    """
    n_atoms = None
    for k, (tstep, bounds, flags, columns, data) in enumerate(pblocks):
        cblock = cblocks.next() if cblocks is not None else None
        if stop is not None and k >= stop:
            return
        if cblocks is not None and cblock is None and cblocks.last_frame_cut(k, ppath, pblocks):
            return
        if data is None:
            continue
        if n_atoms is None:
            n_atoms = data.shape[0]
        elif data.shape[0] != n_atoms:
            raise DumpFormatError(f"{ppath}: atom count changed from {n_atoms} to "
                                  f"{data.shape[0]} at step {tstep}; runs that insert or "
                                  "delete grains are not supported")
        if cblocks is not None:
            if cblock is None:
                raise DumpFormatError(
                    f"{cblocks.path}: ends before step {tstep} (frame {k}) of {ppath}: the "
                    "contact dump is cut short, so contact stresses would cover fewer frames "
                    "than the particles; rerun the case or pass contacts=False")
            if cblock[0] != tstep:
                raise DumpFormatError(f"{cblocks.path}: frame {k} is step {cblock[0]}, but "
                                      f"{ppath} frame {k} is step {tstep}; dump both at one "
                                      "interval")
        yield k, tstep, bounds, flags, columns, data, cblock


def _mda_blocks(path: Path, select: Any) -> Iterator[tuple[int, np.ndarray, str, list[str],
                                                           np.ndarray | None]]:
    """MDAnalysis-backed blocks in the native layout (box header read natively).

    MDAnalysis gives float32 positions/velocities; ``xu yu zu`` are taken as dumped (tilt
    included by LAMMPS) and every other column through ``additional_columns`` (float64).
    """
    from MDAnalysis.coordinates.LAMMPS import DumpReader

    first = next(iter_dump_blocks(path, select=lambda k: False), None)
    if first is None:
        return
    columns = first[3]
    _col(columns, ("xu", "yu", "zu", "vx", "vy", "vz"), path)
    extra = [c for c in columns if c not in ("xu", "yu", "zu", "vx", "vy", "vz")]
    headers = iter_dump_blocks(path, select=lambda k: False)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Reader has no dt information")
        rdr = DumpReader(str(path), lammps_coordinate_convention="unwrapped",
                         additional_columns=extra)
        out_cols = ["xu", "yu", "zu", "vx", "vy", "vz", *extra]
        try:
            for k, ts in enumerate(rdr):
                step, bounds, flags, _, _ = next(headers)
                if not select(k):
                    yield step, bounds, flags, out_cols, None
                    continue
                data = np.column_stack([
                    ts.positions.astype(float), ts.velocities.astype(float),
                    *[np.asarray(ts.data[c], dtype=float) for c in extra]])
                _check_finite(path, k, step, out_cols, data)
                yield step, bounds, flags, out_cols, data
        finally:
            rdr.close()


#: dumps up to this size are counted frame by frame; larger ones estimated from a sample
_COUNT_BYTES = 32 * 1024 * 1024
#: the sample a frame count is estimated from: whole frames up to this many (compressed)
#: bytes, many times gzip's read-ahead (128 kB), so the estimate is good to ~10 %
_SAMPLE_BYTES = 1 << 20


def count_frames(path: str | Path) -> tuple[int, bool]:
    """``(frames, exact)`` of a dump without parsing its numbers.

    Files up to 32 MB are counted (every header read); larger ones are estimated from the
    frames in their first megabyte (the atom count is constant, so frames are about equally
    long): frames read x file size / bytes read, both in the file's own bytes (compressed
    for a gzipped dump). Cut last frames are not counted.
    """
    path = Path(path)
    size = path.stat().st_size
    if size <= _COUNT_BYTES:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", TruncatedFrameWarning)
            return sum(1 for _ in iter_dump_blocks(path, select=lambda k: False)), True
    frames = 0
    try:
        with open(path, "rb") as raw:
            gz = raw.read(2) == b"\x1f\x8b"
            raw.seek(0)
            fh: Any = gzip.GzipFile(fileobj=raw) if gz else raw
            while raw.tell() < _SAMPLE_BYTES:
                line = fh.readline()
                while line and not line.startswith(b"ITEM: TIMESTEP"):
                    line = fh.readline()
                head = [fh.readline() for _ in range(8)]
                if not line or not head[-1]:
                    break
                rows = [fh.readline() for _ in range(int(head[2]))]
                if rows and not rows[-1].endswith(b"\n"):
                    break
                frames += 1
            used = raw.tell()
    except (OSError, EOFError, zlib.error, ValueError, IndexError) as exc:
        raise DumpFormatError(f"{path}: cannot be read ({exc})") from None
    if frames == 0:
        raise DumpFormatError(f"{path}: no complete frame in its first {used} bytes")
    return max(1, round(frames * size / used)), False


def first_entries(path: str | Path) -> int:
    """The number of entries (atoms, contacts) of a dump's first frame, from its header."""
    path = Path(path)
    try:
        with _open_dump(path) as fh:
            line = fh.readline()
            while line and not line.startswith(b"ITEM: TIMESTEP"):
                line = fh.readline()
            fh.readline()
            fh.readline()
            return int(fh.readline() or 0)
    except (OSError, EOFError, zlib.error, ValueError) as exc:
        raise DumpFormatError(f"{path}: cannot be read ({exc})") from None
