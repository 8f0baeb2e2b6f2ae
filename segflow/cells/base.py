"""The protocol every cell kind follows, and the typed records it produces.

A cell kind is one module in :mod:`segflow.cells` holding one :class:`CellType` subclass. It
owns:

* its section of the case description (:attr:`CellType.model`, a pydantic model whose
  ``kind`` literal names the cell);
* its derived geometry, a frozen dataclass (:meth:`CellType.geometry`), and the bulk numbers
  the generic derivation needs from it (:meth:`CellType.bulk`: volume of solid to place,
  expected pressure, characteristic speed);
* its frozen species (rough bases, wall grains) and any cell-specific derived facts;
* its stages and their step counts (:meth:`CellType.stages`; the driver and the campaign
  helpers sum them, nothing else counts steps);
* its initial grains (:meth:`CellType.initial_grains`), template and template context;
* the facts it writes to ``case.json`` (:class:`CellFacts`: kind, dimension, flow and depth
  axes, gravity vector).

The **kind** (``chute``, ``shear_cell``, ``annular``, ``split_bottom``) together with the
**dimension** (2 or 3) is the one vocabulary for "which cell" everywhere: case descriptions,
``case.json``, the campaign's case table and the workflow scripts.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from segflow.schema import Model

if TYPE_CHECKING:
    from segflow.case import Case, Derived

#: Random close packing of monodisperse spheres (Scott & Kilgour 1969; ~0.64) and of
#: monodisperse disks (~0.82-0.84, Berryman 1983). Solid fractions above these are refused.
RCP_3D = 0.64
RCP_2D = 0.84

#: cell names in case.json of older segflow versions, as (kind, dimension)
LEGACY_KINDS = {"chute2d": ("chute", 2), "lees_edwards": ("shear_cell", 3)}


@dataclass(frozen=True)
class Stage:
    """One stage of a cell's engine script (pour, compress, shear, production, ...)."""

    name: str
    steps: int


@dataclass(frozen=True)
class Bulk:
    """What the generic derivation needs from a cell's geometry."""

    #: volume (3D) or area (2D) of solid to place, in length^dimension
    solid: float
    #: pressure at the base (gravity cells) or the expected shear-cell pressure
    expected_pressure: float
    #: speed that sets the Hertz contact time estimate
    char_velocity: float


@dataclass(frozen=True)
class Geometry:
    """Base of the cells' derived-geometry records (lengths in case units)."""

    def to_json(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> Geometry:
        """The record back from ``case.json``'s ``derived.geometry`` (unknown keys ignored)."""
        names = {f.name for f in dataclasses.fields(cls)}
        return cls(**{k: v for k, v in data.items() if k in names})


@dataclass(frozen=True)
class CellFacts:
    """What ``case.json`` says about the cell: read back by :func:`postprocess.read_case`."""

    kind: str
    dimension: int
    flow_axis: str
    depth_axis: str
    gravity: tuple[float, float, float]

    @property
    def label(self) -> str:
        """Human-readable name, e.g. ``chute (2D)``."""
        return f"{self.kind} ({self.dimension}D)"

    def to_json(self) -> dict[str, Any]:
        return {"kind": self.kind, "dimension": self.dimension, "flow_axis": self.flow_axis,
                "depth_axis": self.depth_axis, "gravity": list(self.gravity)}

    @classmethod
    def from_case_json(cls, raw: dict[str, Any]) -> CellFacts:
        """The facts of a ``case.json``; reads the older flat layout (``"cell": "chute2d"``)."""
        cell = raw.get("cell", "unknown")
        if isinstance(cell, dict):
            return cls(kind=str(cell["kind"]), dimension=int(cell["dimension"]),
                       flow_axis=str(cell.get("flow_axis", "x")),
                       depth_axis=str(cell.get("depth_axis", "z")),
                       gravity=_vec3(cell.get("gravity", raw.get("gravity"))))
        kind, dim = LEGACY_KINDS.get(str(cell), (str(cell), int(raw.get("dimension", 3))))
        return cls(kind=kind, dimension=int(raw.get("dimension", dim)),
                   flow_axis=str(raw.get("flow_axis", "x")),
                   depth_axis=str(raw.get("depth_axis", "z")),
                   gravity=_vec3(raw.get("gravity")))


def _vec3(value: Any) -> tuple[float, float, float]:
    if value is None:
        return (0.0, 0.0, 0.0)
    v = [float(x) for x in value]
    if len(v) != 3:
        raise ValueError(f"gravity = {value!r}: expected 3 components")
    return (v[0], v[1], v[2])


#: the mean top of a rough base of frozen grains above its floor, in base-grain diameters:
#: the chute's base grains have their centres in ``[d/2, d]`` (:func:`segflow.packing.base_layer`),
#: mean ``0.75 d``, plus a radius. The fields of every cell with a rough base start there (the
#: turning cells' base, centres in ``[d/2, 3d/4]``, sits ``d/8`` lower on average).
BASE_TOP = 1.25


@dataclass(frozen=True)
class FlowBounds:
    """Where a cell's grains flow, as far as its case and geometry record say: the default
    grid of its fields. The free surface of an open bed is not known from the case; the
    post-processing finds it in the grains (:func:`postprocess.fields.flow_region`).

    ``grid``: ``"profile"`` (bins along ``axis``) or ``"annular"`` (``r_range`` x z);
    ``axis``: the profile axis (``x``, ``y``, ``z``; ``z`` for annular grids); ``floor``: the
    lower bound along it, a wall (a rough base's mean top, a flat floor), or ``None`` where the
    bounds are the box's; ``periodic``: the box is periodic along ``axis`` (its whole length
    is the region); ``free_surface``: the bed is open on top; ``r_range``: the radii of the
    side walls' faces of an annular grid (both ends walls); ``why``: the floor in words.
    """

    grid: str
    axis: str
    floor: float | None
    periodic: bool = False
    free_surface: bool = True
    r_range: tuple[float, float] | None = None
    why: str = ""


@dataclass(frozen=True)
class Scales:
    """The units a cell's results are made dimensionless with (case units).

    Gravity cells: ``time = sqrt(d_s / g)``, ``velocity = sqrt(g d_s)``, ``stress = rho g d_s``,
    ``energy = m_s g d_s``; the gravity-free shear cell: ``time = 1 / gdot`` (strains),
    ``velocity = gdot d_s``, ``stress = rho d_s^2 gdot^2``, ``energy = m_s (gdot d_s)^2``
    (``m_s`` the mass of a small grain: a sphere, a disk per unit thickness in 2D).
    ``time_unit`` names the time scale in plain text (``strains``, ``t/sqrt(d/g)``),
    ``time_label`` as an axis label.
    """

    length: float
    time: float
    velocity: float
    stress: float
    energy: float
    time_unit: str
    time_label: str


@dataclass(frozen=True)
class Drive:
    """What drives a cell's grains, as the run's watchdog bounds them: ``energy`` the most
    kinetic energy per unit mass the drive gives a grain [length^2/time^2]; ``pressure`` a
    pressure it adds beyond the expected one (the shear cell's buoyancy across the box), else
    ``None``; ``text`` the drive in words, for refusals."""

    energy: float
    pressure: float | None
    text: str


def gravity_drive(case: Case, gravity: float, height: float, wall_speed: float) -> Drive:
    """A bed poured under ``gravity`` to ``height``, sheared by a wall at ``wall_speed``: a
    grain falls at most from the loose deposit's top (``height packing / pour_fraction``)
    through the settled bed, and moves at most as fast as the wall."""
    cell = case.cell
    deposit = height * cell.packing / cell.pour_fraction
    return Drive(energy=gravity * (deposit + height) + wall_speed**2, pressure=None,
                 text=f"gravity {gravity:g}" + (f", wall speed {wall_speed:g}"
                                                if wall_speed else ""))


@dataclass
class InitialGrains:
    """Positions, diameters and types of the initial grains, and the simulation box."""

    pos: np.ndarray
    diam: np.ndarray
    type: np.ndarray
    box: dict[str, Any]


def tilted_gravity(gmag: float, angle_deg: float, dimension: int) -> tuple[float, float, float]:
    """Gravity of a slope inclined by ``angle_deg``: x downslope, the last axis normal."""
    th = math.radians(angle_deg)
    if dimension == 3:
        return (gmag * math.sin(th), 0.0, -gmag * math.cos(th))
    return (gmag * math.sin(th), -gmag * math.cos(th), 0.0)


class CellType:
    """A cell kind. Subclasses set the class attributes and implement the hooks."""

    #: the ``kind`` literal of the case section
    kind: ClassVar[str]
    #: the pydantic model of the case section
    model: ClassVar[type[Model]]
    #: the geometry record type (for reading ``case.json`` back)
    geometry_type: ClassVar[type[Geometry]]
    #: whether gravity acts (False: the gravity-free shear cell)
    has_gravity: ClassVar[bool] = True
    #: the README's one-line description
    summary: ClassVar[str] = ""

    @property
    def template(self) -> str:
        """The template name under ``templates/<engine>/`` (without the suffix): the kind."""
        return self.kind

    # ---- description
    def dimension(self, cell: Any) -> int:
        return 3

    # ---- derivation
    def geometry(self, case: Case, gravity: float) -> Geometry:
        raise NotImplementedError

    def bulk(self, case: Case, geom: Geometry, gravity: float) -> Bulk:
        raise NotImplementedError

    def frozen_species(self, case: Case, geom: Geometry) -> list[dict[str, Any]]:
        """Species rows of grains that are not integrated (bases, wall grains)."""
        return []

    def flowing_species_extra(self, case: Case, name: str) -> dict[str, Any]:
        """Extra columns of a flowing species row (e.g. which species rises)."""
        return {}

    def extra(self, case: Case, n_small: int, n_large: int) -> dict[str, Any]:
        """Cell-specific derived facts (JSON-able), merged into ``derived``."""
        return {}

    def warnings(self, case: Case, derived: Derived) -> list[str]:
        """Doubts about a valid case (one line each; the loader emits them as warnings)."""
        return []

    def stages(self, settle_steps: int, run_steps: int) -> tuple[Stage, ...]:
        """The stages of the engine script and their step counts, in order (default: the
        gravity cells' pour, then production)."""
        return (Stage("pour", settle_steps), Stage("production", run_steps))

    # ---- rendering
    def initial_grains(self, case: Case, derived: Derived,
                       rng: np.random.Generator) -> InitialGrains:
        raise NotImplementedError

    def context(self, case: Case, derived: Derived, box: dict[str, Any]) -> dict[str, Any]:
        """The cell's part of the template context (validated numbers and fixed names)."""
        return {}

    def gravity_vector(self, case: Case, gmag: float) -> tuple[float, float, float]:
        return (0.0, 0.0, -gmag) if self.has_gravity else (0.0, 0.0, 0.0)

    def bed_normal(self, case: Case) -> str | None:
        """The axis normal to the cell's base along which a grain's coordinate is its height
        (never wrapped: the box is bounded along it), or ``None`` when the cell has none.

        ``run.steady.observable: com_large`` tracks the large grains' centre of mass along it.
        Default: ``z`` in the gravity cells (gravity along ``-z``, a floor at ``z = 0``);
        the gravity-free shear cell has none.
        """
        return "z" if self.has_gravity else None

    #: the case fields that set the expected pressure (named where a stiffness is refused)
    forcing: ClassVar[str] = "run.gravity"

    def drive(self, case: Case, derived: Derived) -> Drive:
        """What drives the grains (:class:`Drive`), for the watchdog's energy bound."""
        raise NotImplementedError

    # ---- analysis
    def scales(self, case: Case) -> Scales:
        """The units results are made dimensionless with (default: gravity's, :class:`Scales`)."""
        g, d, rho = case.gravity, case.grains.d_small, case.grains.density
        return Scales(length=d, time=math.sqrt(d / g), velocity=math.sqrt(g * d),
                      stress=rho * g * d,
                      energy=grain_mass(d, rho, self.dimension(case.cell)) * g * d,
                      time_unit="t/sqrt(d/g)", time_label="t / √(d/g)")

    def domain(self, case: Case, geom: Geometry, dmax: float
               ) -> tuple[tuple[float, float, float], str]:
        """The LAMMPS box the cell's template builds, in case units, and the ``processors``
        grid it sets (``"* * *"``: LAMMPS's own choice); ``dmax`` is the largest grain
        diameter (:func:`max_diameter`)."""
        raise NotImplementedError(f"cell kind {self.kind!r} declares no domain")

    def wall_faces(self, geom: Geometry) -> tuple[float, float] | None:
        """The radii of the side walls' faces (where the flowing grains touch them: the wall
        grains' fronts) of a cell turning about the z axis; ``None`` for the others."""
        return None

    def bed_floor(self, case: Case, geom: Geometry) -> float:
        """Height of the bed's floor along the bed normal: the rough base's mean top
        (:data:`BASE_TOP` base-grain diameters), 0 on a flat floor."""
        return 0.0

    def flow_bounds(self, case: Case | None, geom: Geometry | None) -> FlowBounds | None:
        """Where the grains flow (:class:`FlowBounds`), or ``None`` where the case or its
        geometry record is unknown (a folder of another tool: its whole box is the region)."""
        return None

    def facts(self, case: Case, derived: Derived) -> CellFacts:
        dim = self.dimension(case.cell)
        return CellFacts(kind=self.kind, dimension=dim, flow_axis="x",
                         depth_axis="y" if dim == 2 else "z",
                         gravity=self.gravity_vector(case, derived.gravity))


# --------------------------------------------------------------------------- shared pieces
def class_diameters(case: Case, rng: np.random.Generator, n_small: int, n_large: int
                    ) -> tuple[np.ndarray, np.ndarray]:
    """The diameters of the small and the large grains: the first draws of the case seed."""
    from segflow.packing import draw_diameters

    g = case.grains
    return (draw_diameters(rng, g.d_small, g.spread, n_small),
            draw_diameters(rng, g.d_large, g.spread, n_large))


def grain_mass(d: float, density: float, dimension: int = 3) -> float:
    """Grain mass: a sphere in 3D; a disk per unit thickness in 2D, ``rho pi d^2 / 4`` (the
    2D templates set it with ``set type N density/disc`` and integrate ``nve/sphere disc``,
    moment of inertia ``m r^2 / 2``)."""
    if dimension == 2:
        return density * math.pi / 4.0 * d**2
    return density * math.pi / 6.0 * d**3


def max_diameter(case: Case) -> float:
    g = case.grains
    return max(g.d_large * (1 + g.spread), g.d_small * (1 + g.spread))


def poured_bed(case: Case, rng: np.random.Generator, d_small: np.ndarray, d_large: np.ndarray,
               footprint: Any, *, d_base: float, rough: bool, dim: int,
               base: np.ndarray | None = None
               ) -> tuple[list[np.ndarray], list[np.ndarray], list[np.ndarray], float]:
    """A rough base (optional) and a loose deposit above it, as lists of parts.

    Returns ``(positions, diameters, types, z_top)``: the base is a jittered monolayer of
    frozen grains (type 3), the deposit large (type 2) and small (type 1) grains arranged as
    the cell's ``initial`` says (``layered``: large below small), poured at the cell's
    ``pour_fraction``; ``z_top`` is the deposit top plus two largest diameters. ``base``:
    the base grains' centres when the cell lays its own base (``rough`` is then implied).
    """
    from segflow.packing import base_layer, pour_deposit

    cell = case.cell
    parts_pos, parts_d, parts_t = [], [], []
    z0 = 0.0
    if rough or base is not None:
        base_pos = base if base is not None else base_layer(rng, footprint, d_base, dim=dim)
        parts_pos.append(base_pos)
        parts_d.append(np.full(len(base_pos), d_base))
        parts_t.append(np.full(len(base_pos), 3))
        z0 = float(base_pos[:, -1].max()) + 0.5 * d_base
    classes = [d_large, d_small]  # layered: large below small
    pos, lab, top = pour_deposit(rng, classes, footprint, z0=z0,
                                 pour_fraction=cell.pour_fraction,
                                 arrangement=cell.initial, dim=dim)
    diam = np.empty(len(lab))
    diam[lab == 0] = d_large[: int(np.sum(lab == 0))]
    diam[lab == 1] = d_small[: int(np.sum(lab == 1))]
    parts_pos.append(pos)
    parts_d.append(diam)
    parts_t.append(np.where(lab == 0, 2, 1))
    return parts_pos, parts_d, parts_t, top + 2.0 * max_diameter(case)


def base_species(case: Case, diameter: float) -> dict[str, Any]:
    """The species row of a rough base of frozen grains (type 3)."""
    return {"type": 3, "name": "base", "frozen": True, "density": case.grains.density,
            "diameter": diameter, "spread": 0.0, "count": None}
