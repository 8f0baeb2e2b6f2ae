"""Cylindrical Couette cell with gravity: rotating inner wall, fixed outer wall, free top.

Rough walls are a layer of wall grains centred on each cylinder (the inner layer turns
rigidly with the wall, type 4; the outer one is fixed, type 3) in front of flat backstops. A
rough bottom is a fixed monolayer of grains on concentric circles 1.1 d apart
(:func:`~segflow.cells._rotating.annulus_base`), the innermost touching the inner wall grains
at their largest radial jitter, so the turning wall passes the base across a gap of at most
0.2 d that no grain enters, whatever its angle. A Cartesian base cut along the walls leaves
holes next to the turning wall where a grain is ground against a fixed base grain (overlaps
of 0.17-0.19 d within a few time units of turning; with the annular base below 0.05 d,
``tests/test_annular_walls.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from pydantic import Field, model_validator

from segflow.cells import _rotating as rot
from segflow.cells.base import Geometry, base_species, class_diameters, poured_bed
from segflow.schema import Model, bounded

if TYPE_CHECKING:
    from segflow.case import Case, Derived
    from segflow.cells.base import InitialGrains


class AnnularCell(Model):
    """Cylindrical Couette cell with gravity: rotating inner wall, fixed outer wall, free top."""

    kind: Literal["annular"]
    inner_radius_d: float = bounded(2.0, 500.0, "inner wall radius R_i [d_small]")
    outer_radius_d: float = bounded(3.0, 1000.0, "outer wall radius R_o [d_small]")
    height_d: float = bounded(2.0, 500.0, "settled fill height [d_small]")
    wall_froude: float = bounded(0.0, 20.0, "inner-wall speed R_i Omega / sqrt(g d_small) [1] "
        "(the poster 'A three-dimensional continuum model for coupled size segregation and "
        "flow': 1)", default=1.0, lo_open=True)
    bottom: Literal["rough", "flat"] = Field(
        default="rough", description="'rough': frozen grains on concentric circles on a flat "
        "floor; 'flat': floor only"
    )
    walls: Literal["rough", "flat"] = Field(
        default="rough",
        description="'rough': a layer of wall grains centred on each cylinder (the inner layer "
        "turns with the wall) in front of a flat backstop; 'flat': frictional flat cylinders",
    )
    packing: rot.Packing
    pour_fraction: rot.PourFraction
    initial: rot.Initial

    @model_validator(mode="after")
    def _radii_ordered(self) -> AnnularCell:
        if self.outer_radius_d <= self.inner_radius_d + 2.0:
            raise ValueError(
                f"outer_radius_d = {self.outer_radius_d} must exceed inner_radius_d = "
                f"{self.inner_radius_d} by more than 2 small diameters"
            )
        return self


@dataclass(frozen=True)
class AnnularGeometry(Geometry):
    inner_radius: float
    outer_radius: float
    height: float
    omega: float
    wall_speed: float
    #: diameter of the rough walls' grains; 0 for flat walls
    wall_grain_diameter: float


class Annular(rot.TurningCell):
    kind = "annular"
    model = AnnularCell
    geometry_type = AnnularGeometry
    summary = ("cylindrical Couette cell with gravity: turning inner wall, fixed outer wall, "
               "rough or flat walls and bottom, free top")
    radii = (("inner_radius", "inner_radius_d"), ("outer_radius", "outer_radius_d"))
    turning = "inner_radius"

    def rough_walls(self, case: Case) -> bool:
        return case.cell.walls == "rough"

    def rough_bottom(self, case: Case) -> bool:
        return case.cell.bottom == "rough"

    def frozen_species(self, case: Case, geom: Geometry) -> list[dict[str, Any]]:
        rows = [base_species(case, case.grains.d_small)]
        if self.rough_walls(case):
            rows.append(rot.turning_wall_species(case, case.grains.d_small, "inner_wall"))
        return rows

    def initial_grains(self, case: Case, derived: Derived,
                       rng: np.random.Generator) -> InitialGrains:
        from segflow.packing import Footprint

        geom = derived.geometry
        assert isinstance(geom, AnnularGeometry)
        d_small, d_large = class_diameters(case, rng, derived.n_small, derived.n_large)
        Ri, Ro = geom.inner_radius, geom.outer_radius
        face = rot.WALL_FACE * geom.wall_grain_diameter

        def annulus(xy: np.ndarray, r: float) -> np.ndarray:
            rr = np.hypot(xy[:, 0], xy[:, 1])
            return (rr > Ri + face + r) & (rr < Ro - face - r)

        fp = Footprint(lo=(-Ro, -Ro), hi=(Ro, Ro), periodic=False, mask=annulus,
                       jitter_inside=True)
        ds = case.grains.d_small
        base = None
        if self.rough_bottom(case):
            # circles from where they touch the wall grains at their largest radial jitter
            # (0.1 d): a gap of at most 0.2 d that no grain enters, whatever the wall's angle
            off = 0.6 * geom.wall_grain_diameter + 0.5 * ds
            base = rot.annulus_base(rng, Ri + off, Ro - off, ds)
        *parts, ztop = poured_bed(case, rng, d_small, d_large, fp, d_base=ds,
                                  rough=base is not None, dim=3, base=base)
        if self.rough_walls(case):
            for radius, wall_type in ((Ri, 4), (Ro, 3)):
                rot.add_wall_ring(rng, parts, radius, geom.wall_grain_diameter, ztop, wall_type)
        return rot.cylinder_grains(case, parts, Ro, geom.wall_grain_diameter, ztop)

    forcing = "run.gravity / cell.wall_froude"

    def wall_faces(self, geom: Geometry) -> tuple[float, float]:
        """The inner and outer wall grains' fronts (the cylinders themselves for flat walls)."""
        assert isinstance(geom, AnnularGeometry)
        face = 0.5 * geom.wall_grain_diameter
        return (geom.inner_radius + face, geom.outer_radius - face)

    def context(self, case: Case, derived: Derived, box: dict[str, Any]) -> dict[str, Any]:
        geom = derived.geometry
        assert isinstance(geom, AnnularGeometry)
        backstop = 0.5 * geom.wall_grain_diameter
        return {"inner_radius": geom.inner_radius, "outer_radius": geom.outer_radius,
                "inner_backstop": geom.inner_radius - backstop,
                "outer_backstop": geom.outer_radius + backstop,
                "bottom": case.cell.bottom, "rough_walls": self.rough_walls(case),
                **rot.rotation_context(geom.omega, box)}


CELL = Annular()
