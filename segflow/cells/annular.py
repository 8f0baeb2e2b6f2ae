"""Cylindrical Couette cell with gravity: rotating inner wall, fixed outer wall, free top."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np
from pydantic import Field, model_validator

from segflow.cells.base import (
    Bulk,
    CellType,
    Geometry,
    InitialGrains,
    Stage,
    base_species,
    class_diameters,
    max_diameter,
    poured_bed,
)
from segflow.schema import Model

if TYPE_CHECKING:
    from segflow.case import Case, Derived


class AnnularCell(Model):
    """Cylindrical Couette cell with gravity: rotating inner wall, fixed outer wall, free top."""

    kind: Literal["annular"]
    inner_radius_d: Annotated[float, Field(ge=2.0, le=500.0)] = Field(
        description="inner wall radius R_i [d_small]"
    )
    outer_radius_d: Annotated[float, Field(ge=3.0, le=1000.0)] = Field(
        description="outer wall radius R_o [d_small]"
    )
    height_d: Annotated[float, Field(ge=2.0, le=500.0)] = Field(
        description="settled fill height [d_small]"
    )
    wall_froude: Annotated[float, Field(gt=0.0, le=20.0)] = Field(
        default=1.0,
        description="inner-wall speed R_i Omega / sqrt(g d_small) [1] (the poster 'A "
        "three-dimensional continuum model for coupled size segregation and flow': 1)",
    )
    bottom: Literal["rough", "flat"] = Field(
        default="rough", description="'rough': frozen grains on a flat floor; 'flat': floor only"
    )
    walls: Literal["rough", "flat"] = Field(
        default="rough",
        description="'rough': a layer of wall grains centred on each cylinder (the inner layer "
        "turns with the wall) in front of a flat backstop; 'flat': frictional flat cylinders",
    )
    packing: Annotated[float, Field(gt=0.2, le=0.7)] = Field(
        default=0.6, description="solid fraction of the settled bed used to count grains [1]"
    )
    pour_fraction: Annotated[float, Field(ge=0.05, le=0.45)] = Field(
        default=0.25, description="solid fraction of the loose random deposit [1]"
    )
    initial: Literal["layered", "mixed"] = Field(
        default="mixed", description="'layered': large grains below small; 'mixed'"
    )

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


def inner_wall_species(case: Case, diameter: float) -> dict[str, Any]:
    """Grains glued to a turning wall: not integrated, moved rigidly by the engine (type 4)."""
    return {"type": 4, "name": "inner_wall", "frozen": True, "density": case.grains.density,
            "diameter": diameter, "spread": 0.0, "count": None}


class Annular(CellType):
    kind = "annular"
    model = AnnularCell
    geometry_type = AnnularGeometry
    template = "annular"
    summary = ("cylindrical Couette cell with gravity: turning inner wall, fixed outer wall, "
               "rough or flat walls and bottom, free top")

    def geometry(self, case: Case, gravity: float) -> AnnularGeometry:
        cell, ds = case.cell, case.grains.d_small
        Ri = cell.inner_radius_d * ds
        omega = cell.wall_froude * math.sqrt(gravity * ds) / Ri
        return AnnularGeometry(inner_radius=Ri, outer_radius=cell.outer_radius_d * ds,
                               height=cell.height_d * ds, omega=omega, wall_speed=omega * Ri,
                               wall_grain_diameter=ds if cell.walls == "rough" else 0.0)

    def bulk(self, case: Case, geom: Geometry, gravity: float) -> Bulk:
        assert isinstance(geom, AnnularGeometry)
        cell, ds = case.cell, case.grains.d_small
        Ri, Ro, H = geom.inner_radius, geom.outer_radius, geom.height
        if cell.walls == "rough":  # the wall grains' front faces bound the flowing annulus
            solid = cell.packing * math.pi * ((Ro - 0.5 * ds) ** 2 - (Ri + 0.5 * ds) ** 2) * H
        else:
            solid = cell.packing * math.pi * (Ro**2 - Ri**2) * H
        return Bulk(solid=solid, expected_pressure=case.grains.density * cell.packing * gravity * H,
                    char_velocity=max(geom.omega * Ri, math.sqrt(gravity * ds)))

    def frozen_species(self, case: Case, geom: Geometry) -> list[dict[str, Any]]:
        rows = [base_species(case, case.grains.d_small)]
        if case.cell.walls == "rough":
            rows.append(inner_wall_species(case, case.grains.d_small))
        return rows

    def stages(self, settle_steps: int, run_steps: int) -> tuple[Stage, ...]:
        return (Stage("pour", settle_steps), Stage("production", run_steps))

    def initial_grains(self, case: Case, derived: Derived,
                       rng: np.random.Generator) -> InitialGrains:
        from segflow.packing import Footprint, cylinder_layer

        geom = derived.geometry
        assert isinstance(geom, AnnularGeometry)
        cell = case.cell
        d_small, d_large = class_diameters(case, rng, derived.n_small, derived.n_large)
        Ri, Ro = geom.inner_radius, geom.outer_radius
        # wall grains (radial jitter 0.1 d) reach 0.6 d into the cell; keep 2 % clearance
        face = 0.62 * geom.wall_grain_diameter

        def annulus(xy: np.ndarray, r: float) -> np.ndarray:
            rr = np.hypot(xy[:, 0], xy[:, 1])
            return (rr > Ri + face + r) & (rr < Ro - face - r)

        fp = Footprint(lo=(-Ro, -Ro), hi=(Ro, Ro), periodic=False, mask=annulus)
        parts_pos, parts_d, parts_t, ztop = poured_bed(
            case, rng, d_small, d_large, fp, d_base=case.grains.d_small,
            rough=cell.bottom == "rough", dim=3)
        if cell.walls == "rough":
            dw = geom.wall_grain_diameter
            for radius, wall_type in ((Ri, 4), (Ro, 3)):
                layer = cylinder_layer(rng, radius, dw, 0.0, ztop)
                parts_pos.append(layer)
                parts_d.append(np.full(len(layer), dw))
                parts_t.append(np.full(len(layer), wall_type))
        pad = 2.0 * max_diameter(case) + geom.wall_grain_diameter
        lo = [-Ro - pad, -Ro - pad, 0.0]
        hi = [Ro + pad, Ro + pad, ztop]
        return InitialGrains(pos=np.vstack(parts_pos), diam=np.concatenate(parts_d),
                             type=np.concatenate(parts_t),
                             box={"lo": lo, "hi": hi, "tilt": None})

    def context(self, case: Case, derived: Derived, box: dict[str, Any]) -> dict[str, Any]:
        geom = derived.geometry
        assert isinstance(geom, AnnularGeometry)
        backstop = 0.5 * geom.wall_grain_diameter
        return {"inner_radius": geom.inner_radius, "outer_radius": geom.outer_radius,
                "inner_backstop": geom.inner_radius - backstop,
                "outer_backstop": geom.outer_radius + backstop,
                "omega": geom.omega, "period": 2.0 * math.pi / geom.omega,
                "bottom": case.cell.bottom, "rough_walls": case.cell.walls == "rough",
                "zhi": 4.0 * box["hi"][2]}  # walls far above any bouncing grain


CELL = Annular()
