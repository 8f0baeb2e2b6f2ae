"""The case-folder contract: what a folder must hold for :func:`postprocess.read_case`.

A DEM case folder -- one that ``segflow run`` wrote, or one that another tool writes -- is
``case.json`` (this module's :class:`CaseFolder`) beside the dumps described by
:data:`FILES`. The post-processing (``postprocess.read_case``, ``iter_frames``,
``profile_fields``, ...) reads nothing else, so a folder that follows the contract is
coarse-grained like one of segflow's own runs.

The contract is exported as JSON Schema (draft 2020-12) by ``segflow schema`` and committed
under ``docs/schema/`` (``make schema`` regenerates the copies; a test checks that they equal
what this module exports):

* ``case-folder`` -- ``case.json`` (:class:`CaseFolder`), with the folder's files and the
  dump columns the reader needs under the annotation ``x-segflow-files`` and the unit
  vocabulary under ``x-segflow-units``;
* ``case`` -- the case description (:class:`segflow.case.Case`), the ``case`` key of
  ``case.json`` and the input of ``segflow run``;
* ``fields-spec`` -- the YAML spec of ``segflow fields`` for dumps without ``case.json``
  (:class:`segflow.fields_spec.ForeignSpec`).

Required keys are exactly those that :func:`postprocess.read_case` requires (``species``,
``dimension``, ``timestep``; ``type``, ``name``, ``diameter``, ``density`` in every species
entry; ``kind`` and ``dimension`` in a ``cell`` object). Everything else is optional, with the
default the reader applies. :func:`validate_case_json` and the reader also check what a JSON
schema cannot say: the ``cell`` dimension equals the top-level ``dimension``, species types
are unique, the flow and depth axes differ.

Units: ``units: "si"`` -- metre, kilogram, second; ``units: "lj"`` -- the case's reduced
units (``sigma``, ``m_lj``, ``tau``; usually the small grain diameter is 1). Each field's
description names its dimension in these units (``[length]``, ``[time]``,
``[length/time^2]``, ...); ``[1]`` is dimensionless.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import re
import typing
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, ValidationError, model_validator
from pydantic.json_schema import SkipJsonSchema
from pydantic_core import PydanticUndefined

from segflow import __version__
from segflow.case import Case
from segflow.cells import CELLS, LEGACY_KINDS
from segflow.fields_spec import ForeignSpec
from segflow.h5io import unit_table, write_text_atomic
from segflow.schema import annotation_members, bounded, optional

__all__ = [
    "CONTACT_ALIASES", "CONTACT_COLUMNS", "CONTRACT_VERSION", "FILES", "PARTICLE_REQUIRED",
    "SCHEMAS", "CaseFolder", "ContractError", "FileContract", "schema", "schema_text",
    "validate_case_json", "write_schema",
]

#: version of the case-folder contract (bumped when a reader needs something new)
CONTRACT_VERSION = 1
DIALECT = "https://json-schema.org/draft/2020-12/schema"

Axis = Literal["x", "y", "z"]
Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
CellKind = Literal[tuple(CELLS)]  # type: ignore[valid-type]
LegacyCell = Literal[tuple(sorted({*CELLS, *LEGACY_KINDS}))]  # type: ignore[valid-type]


class ContractError(ValueError):
    """A ``case.json`` that does not follow the contract (the message names the key)."""


class _Open(BaseModel):
    """A ``case.json`` object: the listed keys are typed, unknown keys are kept (readers
    ignore them), inf and nan are refused."""

    model_config = ConfigDict(strict=True, extra="allow", allow_inf_nan=False, frozen=True)


# --------------------------------------------------------------------------- parts
class SpeciesEntry(_Open):
    """One row of the species table: the grains of one atom type."""

    type: int = bounded(1, None, "atom type of these grains in the dumps (the dump's 'type' "
        "column) [1]; every type of the dumps has one entry, each type once")
    name: str = Field(
        description="species name; 'small' and 'large' name the two flowing classes of a "
        "bidisperse mixture (else the smallest and largest diameter are taken), frozen "
        "species are e.g. 'base', 'inner_wall', 'turning_wall'")
    diameter: float = bounded(0.0, None, "mean grain diameter of the species [length]; the "
        "dumps' 'radius' column gives each grain's own size, this sets kernel widths and names "
        "the classes", lo_open=True)
    density: float = bounded(0.0, None, "intrinsic grain density [mass/length^3]; masses are rho "
        "pi d^3 / 6 (spheres) or, with grain_shape 'disk' in 2D, rho pi d^2 / 4 per unit "
        "thickness; a dumped 'mass' column must agree to rtol 1e-3", lo_open=True)
    frozen: bool = Field(
        default=False,
        description="true for grains that are not integrated (rough bases, wall grains): "
        "they exert wall stresses but are not part of the flowing mixture")
    rising: bool | None = optional("shear cell: true for the species the applied buoyancy lifts, "
        "false for the other; null or absent elsewhere")
    count: int | None = bounded(0, None, "number of grains of this species [1] (informational; "
        "older shear-cell folders need it to recompute the buoyancy)", default=None)
    spread: Annotated[float, Field(ge=0.0)] | SkipJsonSchema[None] = optional("relative "
        "half-width of the uniform diameter distribution [1] (informational)")
    mass: Annotated[float, Field(gt=0.0)] | SkipJsonSchema[None] = optional("mean grain mass of "
        "the species [mass] (informational; the reader computes masses from radius and density)")


class CellFactsRecord(_Open):
    """What the folder says about its cell (the layout of segflow 0.1 and later)."""

    kind: CellKind = Field(
        description="cell kind, the one vocabulary of segflow.cells: chute (slope, gravity "
        "tilted), shear_cell (gravity-free Lees-Edwards box: the reader gives the periodic "
        "image across the depth axis the velocity shear_rate * L_depth), annular, "
        "split_bottom; absent 'cell' means a generic box")
    dimension: Literal[2, 3] = Field(description="2 (disks in the x-y plane) or 3; must "
                                     "equal the top-level 'dimension'")
    flow_axis: Axis = Field(default="x", description="axis of the mean flow")
    depth_axis: Axis = Field(
        default="z", description="axis across the flow (profiles run along it; 'y' in 2D); "
        "must differ from flow_axis")
    gravity: Vec3 | SkipJsonSchema[None] = optional("gravity vector (gx, gy, gz) "
        "[length/time^2]; absent: the top-level 'gravity', else zero")


class EngineRecord(_Open):
    """The engine that wrote the dumps (recorded in every result's provenance)."""

    name: str = Field(description="engine name: lammps, liggghts, or another program's name")
    version: str | SkipJsonSchema[None] = optional("engine version string, e.g. '22 Jul 2025 - "
        "Update 4' (written by segflow run when the run finished)")


class DerivedRecord(_Open):
    """Quantities segflow derived from the case (``segflow.case.Derived.to_json``).

    Readers use ``geometry`` (the cell's typed geometry record) and, in the shear cell,
    ``buoyancy_acceleration``; the rest is informational.
    """

    geometry: dict[str, Any] | SkipJsonSchema[None] = optional("the cell kind's geometry record "
        "(lengths [length], angular speeds [1/time]); its required keys depend on cell.kind (see "
        "allOf); unknown keys are ignored")
    buoyancy_acceleration: dict[str, float] | SkipJsonSchema[None] = optional("shear cell: "
        "applied buoyancy acceleration per species name [length/time^2] (sum of m b over the "
        "grains is zero); absent in older folders, then recomputed from the species table and "
        "case.cell.buoyancy")
    n_small: Annotated[int, Field(ge=0)] | SkipJsonSchema[None] = optional("small grains [1]")
    n_large: Annotated[int, Field(ge=0)] | SkipJsonSchema[None] = optional("large grains [1]")
    contact_time: Annotated[float, Field(gt=0.0)] | SkipJsonSchema[None] = optional("binary "
        "contact time of two small grains [time]")
    timestep: Annotated[float, Field(gt=0.0)] | SkipJsonSchema[None] = optional("integration "
        "timestep [time] (the top-level 'timestep' is the one the reader uses)")
    dump_every: Annotated[int, Field(ge=1)] | SkipJsonSchema[None] = optional("steps between "
        "dump frames [1]")


# --------------------------------------------------------------------------- case.json
class CaseFolder(_Open):
    """``case.json``: the self-description of a DEM case folder.

    Written by ``segflow render``/``segflow run`` (:func:`segflow.render.case_json`), read by
    :func:`postprocess.read_case`. Another tool writes the required keys (``species``,
    ``dimension``, ``timestep``), ``cell`` when the folder is one of segflow's cell kinds, and
    puts ``particles.dump`` (and optionally ``contacts.dump``) beside it; see
    ``x-segflow-files`` for the dump columns. Unknown keys are allowed and ignored.
    """

    # deliberate: one described field per case.json key, each its own type and words
    segflow_version: str | SkipJsonSchema[None] = optional("version of segflow that wrote the "
        "folder (provenance)")
    case: Case | SkipJsonSchema[None] = optional("the validated case description (schema 'case', "
        "segflow.case.Case; segflow run's input); the campaign's continuum and plotting steps "
        "take their set-up from it, the coarse-graining does not read it; other tools leave it "
        "out")
    derived: DerivedRecord | SkipJsonSchema[None] = optional("quantities derived from the case "
        "(segflow.case.Derived)")
    engine: EngineRecord | SkipJsonSchema[None] = optional("the engine that wrote the dumps; "
        "absent: unknown")
    species: Annotated[list[SpeciesEntry], Field(min_length=1)] = Field(
        description="species table: one entry per atom type of the dumps")
    cell: CellFactsRecord | LegacyCell | SkipJsonSchema[None] = optional("the cell's facts (an "
        "object). A bare kind string is the layout of older segflow versions (deprecated; "
        "'chute2d' = chute in 2D, 'lees_edwards' = shear_cell) with the axes and gravity at the "
        "top level. Absent: a generic box (no cell-specific reading)")
    dimension: Literal[2, 3] = Field(
        description="2 (disks moving in the x-y plane; dumps still carry z columns) or 3")
    grain_shape: Literal["sphere", "disk"] | SkipJsonSchema[None] = optional("'disk' in 2D: "
        "masses rho pi d^2 / 4 per unit thickness and area fractions; absent or 'sphere': rho pi "
        "d^3 / 6 (older 2D folders)")
    units: Literal["si", "lj"] = Field(
        default="lj", description="unit system of every number in the folder: 'si' (m, kg, "
        "s) or 'lj' (reduced units sigma, m_lj, tau)")
    timestep: float = bounded(0.0, None, "integration timestep [time]: a frame's time is its "
        "step times this", lo_open=True)
    gravity: Vec3 | SkipJsonSchema[None] = optional("gravity vector [length/time^2] (repeats "
        "cell.gravity for readers of older folders); absent: zero")
    shear_rate: float | None = optional("imposed shear rate of the Lees-Edwards shear cell "
        "[1/time] (the periodic image across the depth axis moves at shear_rate * L_depth along "
        "the flow axis); null for cells driven by gravity or walls")
    flow_axis: Axis | SkipJsonSchema[None] = optional("older layout of cell.flow_axis (repeated "
        "for its readers)")
    depth_axis: Axis | SkipJsonSchema[None] = optional("older layout of cell.depth_axis "
        "(repeated for its readers)")
    steady: dict[str, Any] | SkipJsonSchema[None] = optional("written by segflow run with "
        "run.steady: the steady-state verdict of the production run (chunks, window start "
        "[time], criterion)")

    @model_validator(mode="after")
    def _consistent(self) -> CaseFolder:
        if isinstance(self.cell, CellFactsRecord):
            if self.cell.dimension != self.dimension:
                raise ValueError(f"cell.dimension = {self.cell.dimension} but dimension = "
                                 f"{self.dimension}; they must agree")
            if self.cell.flow_axis == self.cell.depth_axis:
                raise ValueError(f"cell.flow_axis = cell.depth_axis = {self.cell.flow_axis!r}; "
                                 "the axes must differ")
            geo = self.derived.geometry if self.derived is not None else None
            if geo is not None:
                need = {f.name for f in dataclasses.fields(CELLS[self.cell.kind].geometry_type)
                        if f.default is dataclasses.MISSING}
                if need - set(geo):
                    raise ValueError(f"derived.geometry lacks {sorted(need - set(geo))} of the "
                                     f"{self.cell.kind} geometry record")
        types = [s.type for s in self.species]
        if len(set(types)) != len(types):
            raise ValueError(f"species: atom types {types} repeat; give each type once")
        return self


# --------------------------------------------------------------------------- files
#: particle-dump columns the reader needs (positions: ``x y z`` and/or ``xu yu zu``)
PARTICLE_REQUIRED = ("id", "type", "radius", "vx", "vy", "vz")
PARTICLE_POSITIONS = (("x", "y", "z"), ("xu", "yu", "zu"))
PARTICLE_OPTIONAL = ("mass", "ix", "iy", "iz", "omegax", "omegay", "omegaz", "fx", "fy", "fz")
WALL_COLUMNS = ("fx", "fy", "fz", "cx", "cy", "cz")
#: contact-dump columns: force on id1 (normal fn*, tangential ft*), branch b = x_id1 - x_id2
CONTACT_COLUMNS = ("id1", "id2", "fnx", "fny", "fnz", "ftx", "fty", "ftz", "bx", "by", "bz")
#: contract names <- raw LAMMPS names of segflow's contact dump command (no colname)
CONTACT_ALIASES = {
    "c_cprop[1]": "id1", "c_cprop[2]": "id2",
    "c_cpl[4]": "fnx", "c_cpl[5]": "fny", "c_cpl[6]": "fnz",
    "c_cpl[7]": "ftx", "c_cpl[8]": "fty", "c_cpl[9]": "ftz",
    "c_cpl[1]": "bx", "c_cpl[2]": "by", "c_cpl[3]": "bz",
}

_DUMP_FORMAT = (
    "LAMMPS text dump, one frame after another: 'ITEM: TIMESTEP', the step, 'ITEM: NUMBER OF "
    "...', the count, 'ITEM: BOX BOUNDS' with three boundary flags (pp periodic; f, s, m "
    "not periodic) and 'xy xz yz' for a triclinic box, three bound lines, then 'ITEM: ATOMS' "
    "/ 'ITEM: ENTRIES' and the column names. Columns are found by name in any order; extra "
    "columns are ignored; 'ITEM: UNITS' and 'ITEM: TIME' blocks are skipped. Not gzipped "
    "(the fields-spec path reads .gz). 2D: the same three-component columns (z, vz, fz, "
    "omegax, omegay are zero, as LAMMPS writes them) and the box's x-y rectangle is the cell.")


@dataclass(frozen=True)
class FileContract:
    """One file of a case folder, as the schema documents it."""

    name: str
    required: bool
    read_by: str
    description: str
    columns: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"name": self.name, "required": self.required,
                               "read_by": self.read_by, "description": self.description}
        if self.columns:
            out["columns"] = self.columns
        return out


FILES: tuple[FileContract, ...] = (
    FileContract("case.json", True, "postprocess.read_case",
                 "this document (UTF-8 JSON object)"),
    FileContract(
        "particles.dump", True, "postprocess.iter_frames (profile_fields, annular_fields, "
        "box_fields, measurements)",
        "particle frames (LAMMPS 'dump custom'). " + _DUMP_FORMAT + " The atom count stays "
        "the same in every frame; every atom type has a species entry; positions need not "
        "be sorted (the reader sorts by id). read_case does not open it; every reader of "
        "frames needs it.",
        {"required": list(PARTICLE_REQUIRED),
         "positions (one set or both)": [" ".join(p) for p in PARTICLE_POSITIONS],
         "optional": list(PARTICLE_OPTIONAL),
         "walls (optional, per geometric wall W)": [f"W_{c}" for c in WALL_COLUMNS],
         "meaning": {
             "radius": "grain radius [length]",
             "x y z": "positions wrapped into the box [length]",
             "xu yu zu": "unwrapped positions, box tilt included [length]; else x + image "
                         "flags (ix iy iz) times the box edge vectors; else x",
             "vx vy vz": "velocity [length/time]",
             "mass": "grain mass [mass], checked against density and radius",
             "omegax omegay omegaz": "angular velocity [1/time]",
             "fx fy fz": "total force on the grain [force = mass length/time^2]",
             "W_fx W_fy W_fz, W_cx W_cy W_cz": "force on the grain from wall W [force] and "
                                                "the contact point [length]; zero: no "
                                                "contact"}}),
    FileContract(
        "contacts.dump", False, "postprocess.iter_frames (contact stresses)",
        "pair contacts (LAMMPS 'dump local' of compute property/local patom1 patom2 and "
        "compute pair/local dx dy dz fx fy fz p1 p2 p3, named with dump_modify colname). "
        + _DUMP_FORMAT + " Frame for frame at the same steps as particles.dump and not "
        "shorter; a pair listed twice is kept once; ids refer to particles.dump. Absent: "
        "no contact stresses.",
        {"required": list(CONTACT_COLUMNS),
         "accepted raw names": dict(CONTACT_ALIASES),
         "meaning": {"id1 id2": "atom ids of the pair",
                     "fnx fny fnz": "normal force on id1 from id2 [force]",
                     "ftx fty ftz": "tangential force on id1 from id2 [force]",
                     "bx by bz": "branch vector x_id1 - x_id2, minimum image (Lees-Edwards "
                                 "shift included) [length]"}}),
    FileContract(
        "thermo.tsv", False, "postprocess.read_thermo, postprocess.steady",
        "thermo table, tab separated, header line first; stages (pour or compression, then "
        "production) each restart at step 0",
        {"required": ["step", "time"], "optional": ["atoms", "ke", "dmin", "com_large", "..."],
         "meaning": {"step": "timestep number [1]", "time": "time [time]",
                     "ke": "kinetic energy [energy]", "dmin": "smallest centre distance "
                     "over the sum of radii [1]",
                     "com_large": "the large grains' centre of mass along the bed normal, "
                     "mass-weighted (written when run.steady.observable is com_large) "
                     "[length]"}}),
    FileContract("run.json", False, "(provenance; not read by the post-processing)",
                 "segflow run's record: case, engine and version, segflow version, timings, "
                 "watchdog extremes, status"),
    FileContract("in.segflow, data.init, log.lammps, final.restart", False,
                 "(not read by the post-processing)",
                 "the engine script and initial grains segflow rendered, the engine log, the "
                 "final restart file"),
)


# --------------------------------------------------------------------------- validation
def validate_case_json(data: dict[str, Any], source: str = "case.json") -> CaseFolder:
    """Check ``case.json`` content against the contract (as its JSON text is checked).

    Raises :class:`ContractError` naming each offending key, its value and what is allowed.
    """
    try:
        return CaseFolder.model_validate_json(json.dumps(data, allow_nan=False))
    except ValueError as exc:
        if not isinstance(exc, ValidationError):
            raise ContractError(f"{source}: not JSON-able ({exc})") from exc
        lines = [f"{source} breaks the case-folder contract:"]
        for e in exc.errors():
            loc = ".".join(str(p) for p in e["loc"] if not _BRANCH.match(str(p)))
            msg = str(e["msg"]).removeprefix("Value error, ")
            shown = repr(e.get("input"))
            shown = shown if len(shown) < 80 else shown[:77] + "..."
            if not loc:
                line = f"  {msg}"
            elif e["type"] == "missing":
                line = f"  key '{loc}': missing; it is required"
            else:
                line = f"  key '{loc}' = {shown}: {msg}"
            if line not in lines:
                lines.append(line)
        raise ContractError("\n".join(lines)) from None


#: pydantic's names of union branches in an error location (not keys of case.json)
_BRANCH = re.compile(r"^([A-Z]|literal\[|none$|function-|tuple\[|list\[|dict\[)")


# --------------------------------------------------------------------------- export
def _geometry_rules() -> list[dict[str, Any]]:
    """``if cell.kind is K then derived.geometry has K's geometry fields`` for every kind."""
    rules = []
    for kind, cell in CELLS.items():
        geo = TypeAdapter(cell.geometry_type).json_schema()
        geo.pop("title", None)
        geo["description"] = (f"{kind} geometry record "
                              f"({cell.geometry_type.__name__}); unknown keys are ignored")
        rules.append({
            "if": {"properties": {"cell": {"type": "object", "required": ["kind"],
                                           "properties": {"kind": {"const": kind}}}},
                   "required": ["cell"]},
            "then": {"properties": {"derived": {"properties": {"geometry": geo}}}},
        })
    return rules


_ROLE = re.compile(r":\w+:`~?([^`]+)`")


def _tidy(node: Any) -> Any:
    """Drop pydantic's ``"default": null`` where null is not an allowed value (optional keys
    that are simply absent), recursively."""
    if isinstance(node, str):  # docstrings as descriptions: plain text, no reST markup
        return _ROLE.sub(r"\1", node).replace("``", "")
    if isinstance(node, dict):
        allows_null = node.get("type") == "null" or any(
            isinstance(a, dict) and a.get("type") == "null" for a in node.get("anyOf", ()))
        return {k: _tidy(v) if k == "description" or not isinstance(v, str) else v
                for k, v in node.items()
                if not (k == "default" and v is None and not allows_null)}
    if isinstance(node, list):
        return [_tidy(v) for v in node]
    return node


def _header(name: str, title: str, description: str) -> dict[str, Any]:
    return {"$schema": DIALECT,
            "$id": f"urn:segflow:schema:{name}:v{CONTRACT_VERSION}",
            "title": title, "description": description,
            "x-segflow-version": __version__,
            "x-contract-version": CONTRACT_VERSION}


def _case_folder() -> dict[str, Any]:
    doc = _from_model(
        CaseFolder, "case-folder", "segflow case folder (case.json)",
        " ".join((CaseFolder.__doc__ or "").split()) + " Units: 'si' = m, kg, s; 'lj' = "
        "reduced sigma, m_lj, tau; each field names its dimension ([length], [time], ...). "
        "Not expressible here and checked by the reader: cell.dimension equals dimension, "
        "species types are unique, flow and depth axes differ.")
    doc["allOf"] = _geometry_rules()
    doc["x-segflow-files"] = [f.to_json() for f in FILES]
    doc["x-segflow-units"] = _units()
    return doc


def _units() -> dict[str, Any]:
    """The unit vocabulary: what ``[length]``, ``[time]``, ... mean in each unit system."""
    return {"description": "unit words used in the descriptions ([word]) and their CF/UDUNITS "
                           "strings in each 'units' system (3D; in 2D volume is area, "
                           "density mass per area, stress force per length)",
            **{system: unit_table(system, 3) for system in ("si", "lj")}}


def _from_model(model: Any, name: str, title: str, description: str) -> dict[str, Any]:
    """The header of ``name`` over ``model``'s own JSON schema (its title/description replaced)."""
    body = model.model_json_schema()
    doc = _header(name, title, description)
    body.pop("title", None)
    body.pop("description", None)
    doc.update(body)
    return doc


#: the schemas that are one model's own: name -> (model, title, description)
_MODEL_SCHEMAS: dict[str, tuple[Any, str, str]] = {
    "case": (Case, "segflow case description",
             "A DEM case (segflow run's input; the 'case' key of case.json): cell, grains, "
             "contact law, run, output, engine. Lengths ending in _d are multiples of the small "
             "grain diameter. segflow validate checks more than this schema can: volume "
             "fractions sum to 1, the timestep against the contact time, the stiffness against "
             "the expected pressure, the engine's capabilities."),
    "fields-spec": (ForeignSpec, "segflow fields spec (dumps without case.json)",
                    "The YAML spec of 'segflow fields FOLDER --spec SPEC' (segflow.fields_spec): "
                    "the particle and contact dumps, column renaming, species, units, axes and "
                    "boundaries that case.json would otherwise give. Checked by the reader "
                    "beyond this schema: column targets are segflow names, species types unique "
                    "and at least one flowing, disks only in 2D, Lees-Edwards flow and depth "
                    "axes periodic, flow and depth differ, periodicity agrees with the dump's "
                    "box flags."),
}

#: the exported schemas: name -> builder
SCHEMAS: dict[str, Callable[[], dict[str, Any]]] = {
    "case-folder": _case_folder,
    **{name: functools.partial(_from_model, model, name, title, description)
       for name, (model, title, description) in _MODEL_SCHEMAS.items()},
}


def schema(name: str = "case-folder") -> dict[str, Any]:
    """The JSON schema (draft 2020-12) ``name``: ``case-folder``, ``case``, ``fields-spec``."""
    if name not in SCHEMAS:
        raise ValueError(f"schema {name!r}; allowed: {', '.join(SCHEMAS)}")
    return _tidy(SCHEMAS[name]())


def schema_text(name: str = "case-folder") -> str:
    """The schema as the committed file holds it (2-space JSON, one trailing newline)."""
    return json.dumps(schema(name), indent=2, ensure_ascii=False) + "\n"


def write_case_reference(path: str | Path) -> Path:
    """Write :func:`case_reference` to ``path`` atomically."""
    path = Path(path)
    write_text_atomic(path, case_reference())
    return path


def write_schema(name: str, path: str | Path) -> Path:
    """Write :func:`schema_text` to ``path`` atomically."""
    path = Path(path)
    write_text_atomic(path, schema_text(name))
    return path


# --------------------------------------------------------------------------- case reference
_BOUND_SIGNS = (("ge", ">="), ("gt", ">"), ("le", "<="), ("lt", "<"))


def _allowed(annotation: Any, metadata: list[Any]) -> str:
    """The allowed values of a field in words: a list of names, a type with its bounds."""
    members, _ = annotation_members(annotation)
    words = []
    for m in members:
        if typing.get_origin(m) is typing.Literal:
            words.append(", ".join(f"`{json.dumps(v)}`" for v in typing.get_args(m)))
        elif typing.get_origin(m) is dict:
            key, value = typing.get_args(m)
            names = ", ".join(f"`{k}`" for k in typing.get_args(key))
            words.append(f"mapping {names} -> {_allowed(value, [])}")
        elif isinstance(m, type):
            words.append({"float": "number", "int": "integer", "bool": "true / false",
                          "str": "text"}.get(m.__name__, m.__name__))
        else:
            words.append(str(m))
    metas = list(metadata)
    for m in members:
        metas += getattr(m, "__metadata__", ())
    a = typing.get_args(annotation)
    if typing.get_origin(annotation) is typing.Annotated:
        metas += list(a[1:])
    for arg in typing.get_args(annotation):
        if typing.get_origin(arg) is typing.Annotated:
            metas += list(typing.get_args(arg)[1:])
    bounds = []
    # a Field(...) inside an Annotated member carries its bounds in its own metadata
    metas = [m for meta in metas for m in (getattr(meta, "metadata", None) or [meta])]
    for meta in metas:
        for attr, sign in _BOUND_SIGNS:
            value = getattr(meta, attr, None)
            if value is not None:
                bounds.append(f"{sign} {value:g}")
        pattern = getattr(meta, "pattern", None)
        if pattern:
            bounds.append(f"pattern `{pattern}`")
    text = " or ".join(words)
    return f"{text} ({', '.join(dict.fromkeys(bounds))})" if bounds else text


def _default(info: Any) -> str:
    if info.default is PydanticUndefined:
        return "required"
    if info.default is None:
        return "derived (see description)" if annotation_members(info.annotation)[1] else "null"
    return f"`{json.dumps(info.default)}`"


def _model_rows(model: Any, prefix: str, sections: list[tuple[str, Any]]) -> list[str]:
    rows = []
    for name, info in model.model_fields.items():
        members, optional = annotation_members(info.annotation)
        subs = [m for m in members if isinstance(m, type) and issubclass(m, BaseModel)]
        path = f"{prefix}{name}"
        desc = (info.description or "").replace("|", "\\|").replace("\n", " ")
        if not desc and name in ("kind", "model"):
            desc = "selects this section's kind"
        if subs:
            for sub in subs:
                sections.append((path, sub))
            kinds = ", ".join(f"[{s.__name__}](#{path.replace('.', '')}-{s.__name__.lower()})"
                              for s in subs)
            rows.append(f"| `{path}` | section: {kinds} | "
                        f"{'optional (null: off)' if optional else 'required'} | {desc} |")
            continue
        rows.append(f"| `{path}` | {_allowed(info.annotation, info.metadata)} | "
                    f"{_default(info)} | {desc} |")
    return rows


def case_reference() -> str:
    """``docs/case.md``: every field of the case description, generated from the case model
    (:class:`segflow.case.Case`): path, allowed values with bounds, default, description with
    units. ``make schema`` writes it; tests/test_contract.py checks the committed page."""
    lines = [
        "# Case description: every field",
        "",
        "Generated from the case model (`segflow.case.Case`) by `make schema` "
        "(`segflow schema case --markdown`); do not edit by hand. A case file is YAML or "
        "JSON with these keys; `segflow show --yaml PRESET` prints a complete one, "
        "`--set PATH=VALUE` changes any field below (optional ones included), and "
        "`segflow validate` checks more than each field's bounds (volume fractions, the "
        "timestep against the contact time, the stiffness against the expected pressure, "
        "the engine's capabilities). It also warns about a valid but doubtful case: contacts "
        "softer than the rigid-grain limit, a shear cell's buoyancy outside the measured "
        "window, and a 3D chute at or below the slope at which segflow's own runs of its "
        "depth and contact friction came to rest (`segflow.cells.chute.REST_ANGLE_DEG` says "
        "how that was measured).",
        "",
        "Units: `[length]`, `[time]`, `[mass]` are those of `units` (`si`: metres, seconds, "
        "kilograms; `lj`: the case's reduced units). Fields ending in `_d` are multiples of "
        "the small grain diameter `grains.d_small`; `[1]` is dimensionless. A default "
        "'derived' means that segflow computes the value when the field is left out "
        "(`null`).",
        "",
    ]
    sections: list[tuple[str, Any]] = []
    head = ["| field | allowed | default | description |", "|---|---|---|---|"]
    lines += ["## The case", "", *head, *_model_rows(Case, "", sections), ""]
    done = set()
    while sections:
        path, model = sections.pop(0)
        if (path, model) in done:
            continue
        done.add((path, model))
        doc = " ".join((model.__doc__ or "").split("\n\n")[0].split())
        lines += [f"## {path}: {model.__name__}", "", doc, "", *head,
                  *_model_rows(model, f"{path}.", sections), ""]
    return "\n".join(lines).rstrip("\n") + "\n"
