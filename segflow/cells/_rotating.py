"""What the two turning-cylinder cells (:mod:`~segflow.cells.annular`,
:mod:`~segflow.cells.split_bottom`) share: the poured-bed fields of their case sections, the
cell protocol they answer alike (:class:`TurningCell`: geometry record, bulk numbers, drive,
floor, flow region), the species of grains moved rigidly with a turning wall, the ring of wall
grains on a cylinder, the box around the cylinder and the rotation's template context.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Annotated, Any, ClassVar, Literal

import numpy as np
from pydantic import Field

from segflow.cells.base import (
    BASE_TOP,
    Bulk,
    CellType,
    FlowBounds,
    InitialGrains,
    gravity_drive,
    max_diameter,
)

if TYPE_CHECKING:
    from segflow.case import Case, Derived
    from segflow.cells.base import Drive, Geometry

#: the case-section fields of a bed poured into a cylinder
Packing = Annotated[float, Field(gt=0.2, le=0.7, default=0.6,
                                 description="solid fraction of the settled bed used to count "
                                 "grains [1]")]
PourFraction = Annotated[float, Field(ge=0.05, le=0.45, default=0.25,
                                      description="solid fraction of the loose random deposit "
                                      "[1]")]
Initial = Annotated[Literal["layered", "mixed"],
                    Field(default="mixed",
                          description="'layered': large grains below small; 'mixed'")]

#: how far (in wall-grain diameters) the free grains start from a wall grains' cylinder:
#: wall grains (radial jitter 0.1 d) reach 0.6 d into the cell; 2 % clearance
WALL_FACE = 0.62


def circle(rng: np.random.Generator, rho: float, d: float) -> np.ndarray | None:
    """Grains of diameter ``d`` at equal angles on the circle of radius ``rho`` about the z
    axis, at least ``1.1 d`` apart, with a random phase, at ``z = 0``: centres ``(n, 3)``, or
    ``None`` where fewer than 3 fit."""
    n = int(2.0 * np.pi * rho // (1.1 * d))
    if n < 3:
        return None
    th = rng.uniform(0.0, 2.0 * np.pi) + 2.0 * np.pi * np.arange(n) / n
    return np.column_stack([rho * np.cos(th), rho * np.sin(th), np.zeros(n)])


def base_heights(rng: np.random.Generator, xyz: np.ndarray, d: float) -> np.ndarray:
    """``xyz`` with the base grains' heights drawn in ``[d/2, 3d/4]`` (a bumpy monolayer)."""
    xyz[:, 2] = d * (0.5 + 0.25 * rng.uniform(0.0, 1.0, len(xyz)))
    return xyz


def annulus_base(rng: np.random.Generator, r_in: float, r_out: float, d: float) -> np.ndarray:
    """A base of grains of diameter ``d`` on concentric circles every ``1.1 d`` outward from
    ``r_in`` up to ``r_out`` (grains along each circle as :func:`circle`, heights as
    :func:`base_heights`): centres ``(n, 3)``.

    A wall turning past the circles keeps its gap to them whatever its angle: no grain falls
    into a hole next to the turning wall to be ground between a turning wall grain and a
    fixed base grain, as in a Cartesian lattice cut along the wall.
    """
    radii = r_in + 1.1 * d * np.arange(max(int((r_out - r_in) // (1.1 * d)), 0) + 1)
    rings = [c for c in (circle(rng, rho, d) for rho in radii) if c is not None]
    return base_heights(rng, np.vstack(rings), d)


def turning_wall_species(case: Case, diameter: float, name: str) -> dict[str, Any]:
    """Grains glued to a turning wall: not integrated, moved rigidly by the engine (type 4)."""
    return {"type": 4, "name": name, "frozen": True, "density": case.grains.density,
            "diameter": diameter, "spread": 0.0, "count": None}


def add_wall_ring(rng: np.random.Generator, parts: Sequence[list[np.ndarray]], radius: float,
                  d: float, z_top: float, wall_type: int) -> None:
    """Append a layer of wall grains of diameter ``d`` centred on the cylinder of ``radius``
    from the floor to ``z_top`` (:func:`segflow.packing.cylinder_layer`) to the
    ``(positions, diameters, types)`` lists ``parts``."""
    from segflow.packing import cylinder_layer

    layer = cylinder_layer(rng, radius, d, 0.0, z_top)
    parts_pos, parts_d, parts_t = parts
    parts_pos.append(layer)
    parts_d.append(np.full(len(layer), d))
    parts_t.append(np.full(len(layer), wall_type))


def cylinder_grains(case: Case, parts: Sequence[list[np.ndarray]], radius: float,
                    wall_grain_diameter: float, z_top: float) -> InitialGrains:
    """The grains of ``parts`` in a box around the cylinder of ``radius`` (padded by two
    largest grains and a wall grain), from the floor to ``z_top``."""
    parts_pos, parts_d, parts_t = parts
    pad = 2.0 * max_diameter(case) + wall_grain_diameter
    return InitialGrains(pos=np.vstack(parts_pos), diam=np.concatenate(parts_d),
                         type=np.concatenate(parts_t),
                         box={"lo": [-radius - pad, -radius - pad, 0.0],
                              "hi": [radius + pad, radius + pad, z_top], "tilt": None})


def rotation_context(omega: float, box: dict[str, Any]) -> dict[str, Any]:
    """The rotation's part of the template context."""
    return {"omega": omega, "period": 2.0 * math.pi / omega,
            "zhi": 4.0 * box["hi"][2]}  # walls far above any bouncing grain


class TurningCell(CellType):
    """The cell protocol as both turning-cylinder cells answer it alike: the geometry record
    (its radii scaled from the case section by the table ``radii``, the fill height, the
    turning wall's speed, the wall grains), the bulk numbers of the bed between the wall
    faces, the drive, the floor and the flow region.

    A subclass sets ``radii`` (pairs of geometry-record field and case-section field, in small
    diameters), ``turning`` (the record field of the turning wall's radius) and
    :meth:`wall_faces`, and says whether its walls and bottom are rough.
    """

    radii: ClassVar[tuple[tuple[str, str], ...]]
    turning: ClassVar[str]

    def rough_walls(self, case: Case) -> bool:
        """Whether the side walls are a layer of wall grains (else flat cylinders)."""
        return True

    def rough_bottom(self, case: Case) -> bool:
        """Whether the bottom is a monolayer of base grains (else the flat floor)."""
        return True

    def geometry(self, case: Case, gravity: float) -> Geometry:
        """The radii, the fill height, ``omega`` and ``wall_speed`` of the wall turning at the
        Froude number ``radius Omega / sqrt(g d_small)``, the wall grains' diameter (0 for
        flat walls)."""
        cell, ds = case.cell, case.grains.d_small
        sizes = {name: getattr(cell, field) * ds for name, field in self.radii}
        omega = cell.wall_froude * math.sqrt(gravity * ds) / sizes[self.turning]
        return self.geometry_type(**sizes, height=cell.height_d * ds, omega=omega,
                                  wall_speed=omega * sizes[self.turning],
                                  wall_grain_diameter=ds if self.rough_walls(case) else 0.0)

    def bulk(self, case: Case, geom: Geometry, gravity: float) -> Bulk:
        """The bed between the wall faces (the wall grains' fronts, or the flat cylinders) up
        to the fill height, under gravity, sheared by the turning wall."""
        inner, outer = self.wall_faces(geom)
        rec: Any = geom  # either turning cell's record: height, wall_speed
        return Bulk(solid=case.cell.packing * math.pi * (outer**2 - inner**2) * rec.height,
                    expected_pressure=case.grains.density * case.cell.packing * gravity
                    * rec.height,
                    char_velocity=max(rec.wall_speed, math.sqrt(gravity * case.grains.d_small)))

    def drive(self, case: Case, derived: Derived) -> Drive:
        """The poured bed under gravity and its turning wall (:func:`gravity_drive`)."""
        geom: Any = derived.geometry
        return gravity_drive(case, derived.gravity, geom.height, geom.wall_speed)

    def bed_floor(self, case: Case, geom: Geometry) -> float:
        """The rough base's mean top (:data:`BASE_TOP` small diameters: its grains are small
        ones), or the flat floor at 0."""
        return BASE_TOP * case.grains.d_small if self.rough_bottom(case) else 0.0

    def domain(self, case: Case, geom: Geometry, dmax: float
               ) -> tuple[tuple[float, float, float], str]:
        """The square around the outermost wall, padded by two largest grains and a wall
        grain as the template builds it, and the fill height; z is never split."""
        radius = max(float(getattr(geom, name)) for name, _ in self.radii)
        side = 2.0 * (radius + 2.0 * dmax + float(geom.wall_grain_diameter))
        return (side, side, float(geom.height)), "* * 1"

    def flow_bounds(self, case: Case | None, geom: Geometry | None) -> FlowBounds | None:
        """The (r, z) region: between the side walls' faces, in z from the floor to the free
        surface."""
        if case is None or not isinstance(geom, self.geometry_type):
            return None
        rough = self.rough_bottom(case)
        return FlowBounds("annular", "z", self.bed_floor(case, geom),
                          r_range=self.wall_faces(geom),
                          why="the rough base's mean top" if rough else "the flat floor")
