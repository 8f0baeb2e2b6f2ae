"""Coarse-graining of plain LAMMPS and LIGGGHTS dumps: a short YAML spec instead of case.json.

A segflow case folder carries ``case.json``; dumps written by anyone else's script do not.
:func:`read_spec` validates a spec that says what segflow would otherwise read from
``case.json``, :func:`case_from_spec` turns it into the reader's
:class:`~postprocess.frame.CaseData`, :func:`iter_spec_frames` streams the folder's frames and
:func:`fields_from_spec` writes the same HDF5 layout as the campaign's fields stage
(``segflow fields FOLDER --spec SPEC -o OUT.h5``). Before any work the spec is checked
against the dump's first frame (:func:`case_from_spec`), and the kernel and the expected work
against the grid (:func:`fields_from_spec`): a unit slip is one refusal, not an hour of
coarse-graining. Example (the LAMMPS bench chute; ``tests/test_foreign.py`` coarse-grains
that chute's dumps with this very spec)::

    particles: particles.dump.gz          # dump custom; gzip is recognised by its content
    contacts:                             # optional: compute pair/local + property/local
      file: contacts.dump
      format: lammps                      # or liggghts (compute pair/gran/local)
      columns: {"c_ids[1]": id1, "c_ids[2]": id2, "c_pl[1]": bx, "c_pl[2]": by, "c_pl[3]": bz,
                "c_pl[4]": fnx, "c_pl[5]": fny, "c_pl[6]": fnz,
                "c_pl[7]": ftx, "c_pl[8]": fty, "c_pl[9]": ftz}
    units: lj
    dimension: 3
    timestep: 1.0e-4
    axes: {flow: x, depth: z}
    species:
      - {type: 1, name: grains, diameter: from_dump, density: 1.0}
      - {type: 2, name: base, diameter: 1.0, density: 1.0, frozen: true}
    boundaries: {x: periodic, y: periodic, z: wall}   # or z: [wall, open], one per end
    engine: {name: lammps}
    # particle columns named otherwise: columns: {c_r: radius} (dump header -> segflow name)
    # sheared periodic cell: add  lees_edwards: {shear_rate: 0.5}  (flow and depth periodic)

Particle columns segflow reads (after renaming): ``id type`` and ``radius`` (or ``diameter``;
or neither with ``diameters_from_spec: true``, every species giving a diameter), positions
``x y z`` and/or ``xu yu zu`` (or ``ix iy iz``), velocities ``vx vy vz``; optional ``mass``
(checked against ``density * pi d^3 / 6``), ``omegax.. fx..``. Contact columns (``format:
lammps``): ``id1 id2 fnx fny fnz ftx fty ftz bx by bz``: the force on ``id1`` (normal and
tangential) and the branch vector ``x_id1 - x_id2``; with LAMMPS's ``compute pair/local dx dy
dz fx fy fz p1 p2 p3`` these are ``dx dy dz`` -> ``bx by bz``, ``fx fy fz`` -> ``fn*``, ``p1
p2 p3`` -> ``ft*`` (``pair_style granular``, checked on a two-grain LAMMPS run:
:class:`postprocess.frame.Contacts`). ``format: liggghts``: the 15 columns of ``compute
pair/gran/local pos id force_normal force_tangential`` (LIGGGHTS writes them in that fixed
order: ``x1 y1 z1 x2 y2 z2 id1 id2 periodic fn ft``); the branch vector is taken with the
minimum image (as :func:`segflow.engines.liggghts.convert_contacts` does).
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from postprocess.coarse import make_axis
from postprocess.fields import (
    MAX_WORK,
    _check_width,
    check_width_fits,
    estimate_work,
    profile_fields,
    track_frames,
)
from postprocess.frame import CaseData, Frame, Species, axis_index
from postprocess.kernels import make_kernel
from postprocess.reader import (
    _CONTACT_ALIASES,
    ContactStream,
    DumpFormatError,
    _contacts_from_block,
    _frame_from_block,
    count_frames,
    first_entries,
    frame_selector,
    iter_dump_blocks,
    paired_blocks,
)
from segflow.fields_spec import (
    CONTACT_NAMES,
    LIGGGHTS_NAMES,
    ForeignSpec,
    SpecError,
    SpeciesSpec,
    read_spec,
)
from segflow.provenance import provenance

__all__ = ["SpecError", "case_from_spec", "fields_from_spec", "iter_spec_frames", "read_spec"]


# --------------------------------------------------------------------------- case + frames
def _file(folder: Path, name: str, field: str) -> Path:
    path = folder / name
    if not path.is_file():
        raise SpecError(f"field '{field}' = {name!r}: no such file in {folder}")
    return path


def case_from_spec(folder: str | Path, spec: str | Path | dict[str, Any] | ForeignSpec
                   ) -> CaseData:
    """The reader's :class:`CaseData` for a folder of plain dumps described by ``spec``.

    Species with ``diameter: from_dump`` take the mean dumped diameter of their type in the
    first frame. The spec is checked against that first frame before anything else is read,
    each refusal a :class:`SpecError` naming the field, the value and the dump: the box
    flags agree with ``boundaries``; every dump column ``columns`` (``contacts.columns``)
    renames is in the dump (the contact dump); a ``radius`` or ``diameter`` column is there,
    or ``diameters_from_spec: true``; every atom type has a species; a species' diameter
    lies within its type's dumped diameters (to :data:`DIAMETER_TOLERANCE`); the flowing
    grains' diameters and densities are plausible for ``units`` (:data:`UNIT_RANGES`); a
    ``mass`` column agrees with the densities; the box is longer than a grain along each
    axis and holds the grains' volume.
    """
    folder = Path(folder)
    source = None if isinstance(spec, dict | ForeignSpec) else str(spec)
    sp = spec if isinstance(spec, ForeignSpec) else read_spec(spec)
    particles = _file(folder, sp.particles, "particles")
    contacts = _file(folder, sp.contacts.file, "contacts.file") if sp.contacts else None
    first = next(iter_dump_blocks(particles, select=lambda k: k == 0), None)
    if first is None:
        raise DumpFormatError(f"{particles}: no frames")
    _, bounds, flags, header, data = first
    assert data is not None
    _mapped_columns_exist("columns", sp.columns, header, particles)
    if contacts is not None and sp.contacts is not None:
        cfirst = next(iter_dump_blocks(contacts, select=lambda k: False), None)
        if cfirst is not None:
            _mapped_columns_exist("contacts.columns", sp.contacts.columns, cfirst[3], contacts)
    columns = _rename(header, sp.columns, particles)
    if "type" not in columns:
        raise SpecError(f"the particle dump {particles} has no 'type' column (header "
                        f"{header}); map the atom-type column onto 'type' in 'columns'")
    for ax in range(3):
        dumped = flags.split()[ax] == "pp"
        if dumped != sp.boundaries.periodic(ax):
            raise SpecError(
                f"field 'boundaries.{'xyz'[ax]}' = {getattr(sp.boundaries, 'xyz'[ax])!r} but "
                f"the dump's box is {'periodic' if dumped else 'not periodic'} along "
                f"{'xyz'[ax]} (box flags {flags!r} in {particles})")
    diam = _dumped_diameter(columns, data)
    if diam is None and not sp.diameters_from_spec:
        raise SpecError(
            f"the particle dump {particles} has no radius or diameter column (header "
            f"{header}): map one in 'columns' (e.g. c_r: radius), or set "
            "'diameters_from_spec: true' to give every grain its species' diameter")
    types = data[:, columns.index("type")].astype(np.int64)
    unknown = sorted({int(t) for t in np.unique(types)} - {s.type for s in sp.species})
    if unknown:
        raise SpecError(f"field 'species': the particle dump {particles} has atom types "
                        f"{unknown} that the spec does not list (it lists "
                        f"{sorted(s.type for s in sp.species)}); add one entry per type")
    species = []
    for s in sp.species:
        d = s.diameter
        if d == "from_dump":
            if diam is None:
                raise SpecError(f"field 'species' type {s.type}: diameter 'from_dump' but "
                                f"{particles} has no radius or diameter column (header "
                                f"{columns}); map one in 'columns' or give the diameter")
            rows = data[:, columns.index("type")] == s.type
            if not rows.any():
                raise SpecError(f"field 'species' type {s.type}: diameter 'from_dump' but the "
                                f"first frame of {particles} has no atom of type {s.type}")
            d = float(np.mean(diam[rows]))
        elif diam is not None:
            _diameter_matches(s, diam[types == s.type], particles)
        species.append(Species(type=s.type, name=s.name, diameter=float(d),
                               density=s.density, frozen=s.frozen))
    _check_units(sp, species, columns, data, types, diam, bounds, particles)
    le = sp.boundaries.lees_edwards
    return CaseData(
        path=folder, raw={"foreign_spec": sp.model_dump(mode="json")}, species=species,
        kind="foreign", dimension=sp.dimension, units=sp.units, timestep=sp.timestep,
        gravity=np.zeros(3), shear_rate=None if le is None else le.shear_rate,
        flow_axis=axis_index(sp.axes.flow), depth_axis=axis_index(sp.axes.depth),
        engine=sp.engine.model_dump(), particles_path=particles, contacts_path=contacts,
        thermo_path=None, description={"foreign_spec": sp.model_dump(mode="json")},
        disks=sp.disks, origin="the spec" if source is None else f"the spec {source}",
    )


def _mapped_columns_exist(field: str, mapping: dict[str, str], header: list[str],
                          path: Path) -> None:
    """Every dump column the spec renames must be a column of the dump."""
    missing = [c for c in mapping if c not in header]
    if missing:
        raise SpecError(f"field '{field}': the spec maps {missing} but {path} has no such "
                        f"column (its header: {' '.join(header)})")


#: a spec diameter may lie this far (relative) outside the dumped diameters of its type
DIAMETER_TOLERANCE = 0.05


def _diameter_matches(s: SpeciesSpec, dumped: np.ndarray, path: Path) -> None:
    """The spec's diameter of a species lies within the size spread the dump gives it."""
    if dumped.size == 0:
        return
    lo, hi = float(dumped.min()), float(dumped.max())
    d = float(s.diameter)  # type: ignore[arg-type]
    if (1 - DIAMETER_TOLERANCE) * lo <= d <= (1 + DIAMETER_TOLERANCE) * hi:
        return
    spread = f"{lo:.4g}" if hi <= lo * (1 + 1e-9) else f"{lo:.4g} to {hi:.4g}"
    raise SpecError(
        f"field 'species' type {s.type} ({s.name}): diameter {d:g} in the spec, but the "
        f"dump's radius column gives this type diameters {spread} in {path}: the spec "
        "must use the dump's length unit (or give diameter: from_dump)")


#: plausible flowing-grain diameters and densities in each unit system: values outside say
#: that the spec's units are not the dump's (a metre dump read as lj, or the reverse)
UNIT_RANGES = {"lj": {"diameter": (1e-2, 1e3), "density": (1e-3, 1e3)},
               "si": {"diameter": (1e-7, 10.0), "density": (50.0, 5e4)}}


def _check_units(sp: ForeignSpec, species: list[Species], columns: list[str],
                 data: np.ndarray, types: np.ndarray, diam: np.ndarray | None,
                 bounds: np.ndarray, path: Path) -> None:
    """The spec's units against the grains' sizes and densities, the dump's masses and the
    box: refuse what cannot be (grains filling more than the box, masses that disagree with
    the densities) and sizes or densities far outside what the unit system means."""
    other = {"lj": "si", "si": "lj"}[sp.units]
    flowing = [s for s in species if not s.frozen]
    for what in ("diameter", "density"):
        lo, hi = UNIT_RANGES[sp.units][what]
        for s in flowing:
            value = getattr(s, what)
            if not lo <= value <= hi:
                raise SpecError(
                    f"field 'units' = {sp.units!r}: species type {s.type} ({s.name}) has "
                    f"{what} {value:g}, outside {lo:g} to {hi:g}, what {sp.units!r} units "
                    f"give grains; the dump looks like {other!r} units: set units: {other}, "
                    "or check the spec's numbers")
    table = {s.type: s for s in species}
    d = diam if diam is not None else np.array([table[int(t)].diameter for t in types])
    rho = np.array([table[int(t)].density for t in types])
    if "mass" in columns:
        expect = rho * np.pi * (d**2 / 4 if sp.disks else d**3 / 6)
        flow = np.isin(types, [s.type for s in flowing])
        ratio = data[:, columns.index("mass")] / expect
        bad = flow & ~(np.abs(ratio - 1.0) < 1e-3)
        if np.any(bad):
            k = int(np.flatnonzero(bad)[0])
            s = table[int(types[k])]
            raise SpecError(
                f"field 'species' type {s.type} ({s.name}): density {s.density:g} in the "
                f"spec, but the mass column of {path} gives its grains the density "
                f"{s.density * ratio[k]:.4g} (mass / volume); the densities must be in the "
                f"dump's units ({sp.units!r})")
    lengths = np.asarray(bounds[:, 1] - bounds[:, 0], dtype=float)
    dmax = max(s.diameter for s in flowing)
    short = [ax for ax in range(sp.dimension) if lengths[ax] < dmax]
    if short:
        ax = short[0]
        raise SpecError(
            f"field 'species': the box of {path} is {lengths[ax]:.4g} long along "
            f"{'xyz'[ax]}, shorter than a grain ({dmax:g}): the diameters are not in the "
            "dump's length unit")
    if sp.dimension == 2:
        vol, solid = float(lengths[0] * lengths[1]), float(np.sum(np.pi * d**2 / 4))
    else:
        vol, solid = float(np.prod(lengths)), float(np.sum(np.pi * d**3 / 6))
    if solid > vol:
        raise SpecError(
            f"field 'species': the grains' {'area' if sp.dimension == 2 else 'volume'} from "
            f"their diameters, {solid:.4g}, exceeds the box of {path} ({vol:.4g}): the "
            "diameters are not in the dump's length unit")


def _rename(columns: list[str], mapping: dict[str, str], path: Path) -> list[str]:
    out = [mapping.get(c, c) for c in columns]
    dup = sorted({c for c in out if out.count(c) > 1})
    if dup:
        raise SpecError(f"field 'columns': {path} would have the columns {dup} twice after "
                        f"renaming (header {columns})")
    return out


def _dumped_diameter(columns: list[str], data: np.ndarray) -> np.ndarray | None:
    if "radius" in columns:
        return 2.0 * data[:, columns.index("radius")]
    if "diameter" in columns:
        return data[:, columns.index("diameter")]
    return None


def _particle_block(case: CaseData, sp: ForeignSpec, columns: list[str], data: np.ndarray,
                    path: Path) -> tuple[list[str], np.ndarray]:
    """Rename the dump's columns and supply ``radius`` (from ``diameter`` or the species)."""
    columns = _rename(columns, sp.columns, path)
    if "radius" in columns:
        return columns, data
    if "diameter" in columns:
        r = 0.5 * data[:, columns.index("diameter")]
    else:
        if "type" not in columns:
            raise DumpFormatError(f"{path}: no 'type' column; header has {columns}")
        lut = np.zeros(max(s.type for s in case.species) + 1)
        for s in case.species:
            lut[s.type] = 0.5 * s.diameter
        t = data[:, columns.index("type")].astype(np.int64)
        if t.min() < 0 or t.max() >= lut.size:
            bad = int(t[(t < 0) | (t >= lut.size)][0])
            raise DumpFormatError(f"{path}: atom type {bad} not in the spec's species table "
                                  f"(types {sorted(s.type for s in case.species)})")
        r = lut[t]
    return [*columns, "radius"], np.column_stack([data, r])


def _liggghts_contacts(frame: Frame, columns: list[str], data: np.ndarray, mapping: dict[str, str],
                       path: Path, step: int) -> tuple[list[str], np.ndarray]:
    """LIGGGHTS pair/gran/local rows -> segflow contact columns (minimum-image branch)."""
    cols = [mapping.get(c, c) for c in columns]
    if all(n in cols for n in LIGGGHTS_NAMES):
        a = data[:, [cols.index(n) for n in LIGGGHTS_NAMES]]
    elif len(columns) == len(LIGGGHTS_NAMES):
        a = data          # by position: LIGGGHTS writes them in one fixed order
    else:
        raise DumpFormatError(
            f"{path}: step {step}: {len(columns)} contact columns {columns}; format 'liggghts' "
            f"needs the 15 of 'compute pair/gran/local pos id force_normal force_tangential' "
            f"({' '.join(LIGGGHTS_NAMES)}), by name via contacts.columns or in that order")
    box = frame.box
    b = a[:, 0:3] - a[:, 3:6]
    for ax in range(3):
        if box.periodic[ax]:
            L = box.lengths[ax]
            b[:, ax] -= np.round(b[:, ax] / L) * L
    out = np.column_stack([a[:, 6:8], a[:, 9:15], b])
    return list(CONTACT_NAMES), out


def iter_spec_frames(folder: str | Path, spec: Any, start: int = 0, stop: int | None = None,
                     step: int = 1, *, contacts: bool = True,
                     case: CaseData | None = None) -> Iterator[Frame]:
    """Stream the frames ``start:stop:step`` of a folder of plain dumps (see :func:`read_spec`).

    Contact frames are matched to particle frames by timestep; Lees-Edwards boundaries give
    the depth-axis images the velocity ``shear_rate * L_depth`` along the flow axis.
    """
    sp = spec if isinstance(spec, ForeignSpec) else read_spec(spec)
    case = case if case is not None else case_from_spec(folder, sp)
    select = frame_selector(start, stop, step)
    ppath = case.particles_path
    cpath = case.contacts_path if contacts else None
    cblocks = ContactStream(cpath, select) if cpath is not None else None
    pblocks = iter_dump_blocks(ppath, select=select)
    for _, tstep, bounds, flags, columns, data, cblock in paired_blocks(ppath, pblocks, cblocks,
                                                                        stop):
        cols, data = _particle_block(case, sp, columns, data, ppath)
        frame = _frame_from_block(case, ppath, tstep, bounds, flags, cols, data)
        if case.shear_rate:
            g, f = case.depth_axis, case.flow_axis
            frame.box.image_velocity[g, f] = case.shear_rate * frame.box.lengths[g]
        if cblock is not None:
            assert cpath is not None and sp.contacts is not None
            _, _, _, ccols, cdata = cblock
            assert cdata is not None
            if sp.contacts.format == "liggghts":
                ccols, cdata = _liggghts_contacts(frame, ccols, cdata, sp.contacts.columns,
                                                  cpath, tstep)
            else:
                ccols = [sp.contacts.columns.get(c, _CONTACT_ALIASES.get(c, c)) for c in ccols]
            frame.contacts = _contacts_from_block(frame, cpath, tstep, ccols, cdata)
        yield frame


# --------------------------------------------------------------------------- fields
def fields_from_spec(folder: str | Path, spec: str | Path | dict[str, Any] | ForeignSpec,
                     out: str | Path | None = None, *, nbins: int = 50,
                     bin_edges: np.ndarray | None = None, kernel: str = "gaussian",
                     width: float | None = None, window: int = 1,
                     frames: slice | None = None, max_work: float | None = None,
                     confirm: bool = False, report: Any = None) -> Any:
    """Depth profiles (:func:`postprocess.profile_fields`) of a folder of plain dumps.

    The grid runs along ``axes.depth``; its ends are walls or open as ``boundaries`` says
    (a wall end mirrors the kernel, so a wall-bounded grid conserves mass). Before any frame
    beyond the first is read, the spec is checked against the dump (:func:`case_from_spec`:
    mapped columns, radius column, diameters, units, masses, box), the kernel width against
    the grid (its cut-off ``3 width`` must fit) and the expected work
    (:class:`postprocess.fields.FieldsWork`, passed to ``report``) against ``max_work``
    (default :data:`postprocess.fields.MAX_WORK` kernel weights; ``confirm`` runs it
    anyway); ``report`` then gets a progress line every 10 s. With ``out`` the fields go
    to an HDF5 file in the campaign's layout, whose provenance holds the spec.
    Returns the :class:`~postprocess.fields.ProfileFields`.
    """
    if not (isinstance(nbins, int) and nbins >= 1) and bin_edges is None:
        raise ValueError(f"nbins={nbins!r}: need a whole number >= 1")
    folder = Path(folder)
    sp = spec if isinstance(spec, ForeignSpec) else read_spec(spec)
    case = case_from_spec(folder, sp if isinstance(spec, dict | ForeignSpec) else spec)
    f0, f1, fs = (0, None, 1) if frames is None else (frames.start or 0, frames.stop,
                                                       frames.step or 1)
    g = case.depth_axis
    kern = make_kernel(kernel, _check_width(case, width))
    first = next(iter_spec_frames(folder, sp, f0, f1, fs, contacts=False, case=case), None)
    if first is None:
        raise DumpFormatError(f"{case.particles_path}: no frames in the selection {frames}")
    grid = make_axis(first.box, g, nbins=None if bin_edges is not None else nbins,
                     bin_edges=bin_edges, walls=sp.boundaries.walls(g))
    check_width_fits(kern, {"xyz"[g]: float(grid.edges[-1] - grid.edges[0])}, case)
    n_all, exact = count_frames(case.particles_path)
    n_frames = len(range(f0, n_all if f1 is None else min(f1, n_all), fs))
    contacts = 0 if case.contacts_path is None else first_entries(case.contacts_path)
    work = estimate_work(case, first, [grid], kern, frames=n_frames, exact=exact,
                         contacts=contacts)
    work.check(MAX_WORK if max_work is None else max_work, confirm)
    if report is not None:
        report(work.line())
    stream = track_frames(iter_spec_frames(folder, sp, f0, f1, fs, case=case), n_frames,
                          report, exact=exact)
    fields = profile_fields(
        case=case, frames_iter=stream, nbins=None if bin_edges is not None else nbins,
        bin_edges=bin_edges, kernel=kern, width=kern.width, window=window, frames=frames,
        walls=sp.boundaries.walls(g))
    if out is not None:
        spec_json = sp.model_dump(mode="json")
        prov = provenance(case={"foreign_spec": spec_json}, engine=case.engine, stage="fields",
                          inputs={"folder": str(folder), "spec": spec_json,
                                  "spec_file": None if isinstance(spec, dict | ForeignSpec)
                                  else str(spec),
                                  "particles": str(case.particles_path),
                                  "contacts": None if case.contacts_path is None
                                  else str(case.contacts_path),
                                  "settings": fields.settings})
        fields.to_hdf5(out, prov)
    return fields
