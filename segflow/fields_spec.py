"""The fields spec: what ``case.json`` would give for dumps segflow did not write.

The YAML spec of ``segflow fields FOLDER --spec SPEC`` as pydantic models (particle and contact
dumps, column renaming, species, units, axes, boundaries) and :func:`read_spec`, whose errors
name the field, the value and what is allowed. It belongs to the case-folder contract
(``segflow schema fields-spec`` is built from :class:`ForeignSpec`); the reading of the dumps
it describes is :mod:`postprocess.foreign`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from segflow.safeio import InputError, load_file

__all__ = ["CONTACT_NAMES", "LIGGGHTS_NAMES", "PARTICLE_NAMES", "ForeignSpec", "SpecError",
           "read_spec"]

#: segflow's particle column names a spec may map dump columns onto
PARTICLE_NAMES = ("id", "type", "radius", "diameter", "mass", "x", "y", "z", "xu", "yu", "zu",
                  "ix", "iy", "iz", "vx", "vy", "vz", "omegax", "omegay", "omegaz",
                  "fx", "fy", "fz")
#: segflow's contact column names (``format: lammps``)
CONTACT_NAMES = ("id1", "id2", "fnx", "fny", "fnz", "ftx", "fty", "ftz", "bx", "by", "bz")
#: LIGGGHTS ``compute pair/gran/local pos id force_normal force_tangential``, fixed order
LIGGGHTS_NAMES = ("x1", "y1", "z1", "x2", "y2", "z2", "id1", "id2", "periodic",
                  "fnx", "fny", "fnz", "ftx", "fty", "ftz")
_NAME = r"^[A-Za-z_][A-Za-z0-9_]{0,63}$"
_COLUMN = r"^[A-Za-z_][A-Za-z0-9_\[\]]{0,63}$"


class SpecError(ValueError):
    """A foreign-data spec that cannot be used; the message names the field and the value."""


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


Positive = Annotated[float, Field(gt=0)]
Column = Annotated[str, Field(pattern=_COLUMN)]
End = Literal["wall", "open"]


class SpeciesSpec(_Model):
    """One atom type of the dumps."""

    type: Annotated[int, Field(ge=1, le=1000)] = Field(
        description="atom type in the dump's 'type' column [1]")
    name: Annotated[str, Field(pattern=_NAME)] = Field(
        description="species name ('small'/'large' name the classes of a bidisperse mixture)")
    diameter: Positive | Literal["from_dump"] = Field(
        description="mean diameter [length], or 'from_dump': the mean of the first frame's "
        "radius/diameter column for this type")
    density: Positive = Field(description="intrinsic grain density [mass/length^3]")
    frozen: bool = Field(default=False, description="grains that are not integrated (bases, "
                         "wall grains)")


class ContactsSpec(_Model):
    """The contact dump (optional)."""

    file: Annotated[str, Field(min_length=1)] = Field(
        description="contact dump file in the folder (dump local; .gz read as is)")
    format: Literal["lammps", "liggghts"] = Field(
        default="lammps", description="lammps: compute property/local patom1 patom2 + "
        "pair/local dx dy dz fx fy fz p1 p2 p3; liggghts: compute pair/gran/local pos id "
        "force_normal force_tangential (15 columns, fixed order)")
    columns: dict[Column, Column] = Field(
        default_factory=dict, description="dump header name -> segflow contact column "
        "(id1 id2 fnx fny fnz ftx fty ftz bx by bz), where they differ")

    @model_validator(mode="after")
    def _targets(self) -> ContactsSpec:
        allowed = CONTACT_NAMES if self.format == "lammps" else LIGGGHTS_NAMES
        for src, dst in self.columns.items():
            if dst not in allowed:
                raise ValueError(f"columns.{src} = {dst!r}: not a {self.format} contact column; "
                                 f"allowed {list(allowed)}")
        return self


class Axes(_Model):
    """Which box axes the flow and the profiles run along (they must differ)."""

    flow: Literal["x", "y", "z"] = Field(description="axis of the mean flow")
    depth: Literal["x", "y", "z"] = Field(description="axis the profiles run along")

    @model_validator(mode="after")
    def _distinct(self) -> Axes:
        if self.flow == self.depth:
            raise ValueError(f"flow = depth = {self.flow!r}: the flow and depth axes must differ")
        return self


class LeesEdwards(_Model):
    """A sheared periodic box (fix deform ... remap v): the image across depth moves."""

    shear_rate: float = Field(description="imposed shear rate dV_flow/d(depth) [1/time]")


_END_DOC = ("periodic, wall (the kernel is mirrored back: mass conserved) or open (the part "
            "beyond is lost), or [lower, upper]; must agree with the dump's box flags")


class Boundaries(_Model):
    """Boundaries of the box along each axis."""

    x: Literal["periodic", "wall", "open"] | tuple[End, End] = Field(
        default="periodic", description=_END_DOC)
    y: Literal["periodic", "wall", "open"] | tuple[End, End] = Field(
        default="periodic", description=_END_DOC)
    z: Literal["periodic", "wall", "open"] | tuple[End, End] = Field(
        default="periodic", description=_END_DOC)
    lees_edwards: LeesEdwards | None = Field(
        default=None, description="sheared periodic box (flow and depth axes periodic)")

    def periodic(self, axis: int) -> bool:
        return getattr(self, "xyz"[axis]) == "periodic"

    def walls(self, axis: int) -> tuple[bool, bool] | None:
        b = getattr(self, "xyz"[axis])
        if b == "periodic":
            return None
        lo, hi = (b, b) if isinstance(b, str) else b
        return lo == "wall", hi == "wall"


class EngineSpec(_Model):
    """The engine that wrote the dumps (recorded in the provenance)."""

    name: Literal["lammps", "liggghts", "other"] = Field(default="other",
                                                         description="engine name")
    version: Annotated[str, Field(max_length=80, pattern=r"^[\w .:+()/-]*$")] = Field(
        default="", description="engine version string")


class ForeignSpec(_Model):
    """What segflow would otherwise read from case.json, for dumps it did not write."""

    particles: Annotated[str, Field(min_length=1)] = Field(
        description="particle dump file in the folder (dump custom; .gz read as is); "
        "columns id type radius (or diameter) x y z and/or xu yu zu, vx vy vz")
    columns: dict[Column, Column] = Field(
        default_factory=dict, description="dump header name -> segflow particle column, "
        "where they differ (e.g. c_r: radius)")
    contacts: ContactsSpec | None = Field(default=None, description="the contact dump; "
                                          "absent: no contact stresses")
    species: Annotated[list[SpeciesSpec], Field(min_length=1)] = Field(
        description="one entry per atom type, each type once, at least one flowing")
    units: Literal["lj", "si"] = Field(default="lj", description="unit system: lj (reduced) "
                                       "or si (m, kg, s)")
    dimension: Literal[2, 3] = Field(default=3, description="2 or 3")
    disks: bool = Field(default=False, description="2D grains are disks (mass rho pi d^2 / 4 "
                        "per unit thickness); needs dimension 2")
    timestep: Positive = Field(description="timestep [time]: a frame's time is step times this")
    axes: Axes = Field(description="flow and depth axes")
    boundaries: Boundaries = Field(default_factory=Boundaries,
                                   description="box boundaries along x, y, z")
    engine: EngineSpec = Field(default_factory=EngineSpec, description="the engine that "
                               "wrote the dumps")
    diameters_from_spec: bool = Field(
        default=False, description="the particle dump has no radius or diameter column: "
        "every grain has its species' diameter (each species then needs a number)")

    @model_validator(mode="after")
    def _check(self) -> ForeignSpec:
        for src, dst in self.columns.items():
            if dst not in PARTICLE_NAMES:
                raise ValueError(f"columns.{src} = {dst!r}: not a segflow particle column; "
                                 f"allowed {list(PARTICLE_NAMES)}")
        types = [s.type for s in self.species]
        if len(set(types)) != len(types):
            raise ValueError(f"species: atom types {types} repeat; give each type once")
        if not any(not s.frozen for s in self.species):
            raise ValueError("species: every species is frozen; at least one must flow")
        if self.disks and self.dimension != 2:
            raise ValueError(f"disks = true needs dimension 2, got {self.dimension}")
        le = self.boundaries.lees_edwards
        if le is not None:
            for role in ("flow", "depth"):
                ax = getattr(self.axes, role)
                if getattr(self.boundaries, ax) != "periodic":
                    raise ValueError(
                        f"boundaries.lees_edwards needs the {role} axis {ax!r} periodic, got "
                        f"boundaries.{ax} = {getattr(self.boundaries, ax)!r}")
        return self


def _format(err: ValidationError, source: str) -> str:
    lines = [f"invalid foreign-data spec ({source}):"]
    for e in err.errors():
        loc = ".".join(str(p) for p in e["loc"] if not str(p).startswith(("function-", "tuple[")))
        loc = loc or "(top level)"
        shown = repr(e.get("input"))
        shown = shown if len(shown) < 80 else shown[:77] + "..."
        if e["type"] == "missing":
            lines.append(f"  field '{loc}': missing; it is required")
        elif e["type"] == "extra_forbidden":
            lines.append(f"  field '{loc}' = {shown}: unknown key; allowed keys: "
                         f"{_allowed_keys(e['loc'])}")
        else:
            msg = str(e["msg"]).removeprefix("Value error, ")
            lines.append(f"  field '{loc}' = {shown}: {msg}")
    return "\n".join(lines)


def _allowed_keys(loc: tuple[Any, ...]) -> list[str]:
    model: Any = ForeignSpec
    for part in loc[:-1]:
        if isinstance(part, int):
            continue
        field = model.model_fields.get(part)
        ann = getattr(field, "annotation", None)
        sub = [a for a in getattr(ann, "__args__", (ann,)) if isinstance(a, type)
               and issubclass(a, BaseModel)]
        if not sub and ann is not None:
            for a in getattr(ann, "__args__", ()):
                sub += [b for b in getattr(a, "__args__", ()) if isinstance(b, type)
                        and issubclass(b, BaseModel)]
        if not sub:
            break
        model = sub[0]
    return sorted(model.model_fields)


def read_spec(spec: str | Path | dict[str, Any]) -> ForeignSpec:
    """Validate a spec (YAML/JSON file or mapping); errors name field, value and what is
    allowed."""
    if isinstance(spec, dict):
        data, source = spec, "mapping"
    else:
        source = str(spec)
        try:
            data = load_file(spec, what="foreign-data spec")
        except (InputError, OSError) as err:
            raise SpecError(f"foreign-data spec {source}: {err}") from None
    if not isinstance(data, dict):
        raise SpecError(f"foreign-data spec {source}: must be a mapping of keys to values, got "
                        f"{type(data).__name__}")
    try:
        return ForeignSpec.model_validate(data)
    except ValidationError as err:
        raise SpecError(_format(err, source)) from None
