"""Periodic chute on a rough base of frozen grains, with tilted gravity and a free surface."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from pydantic import Field, model_validator

from segflow.cells.base import (
    BASE_TOP,
    RCP_2D,
    RCP_3D,
    Bulk,
    CellType,
    FlowBounds,
    Geometry,
    InitialGrains,
    base_species,
    class_diameters,
    gravity_drive,
    poured_bed,
    tilted_gravity,
)
from segflow.schema import Model, bounded, check

if TYPE_CHECKING:
    from segflow.case import Case, Derived
    from segflow.cells.base import Drive


class ChuteCell(Model):
    """Periodic chute on a rough base of frozen grains, with tilted gravity and a free surface.

    3D: x downslope, y cross-slope, z normal to the base. 2D (``dimension: 2``, disks): x
    downslope, y normal to the base. The bed is poured under (untilted) gravity, then gravity
    is tilted to ``angle_deg``.
    """

    kind: Literal["chute"]
    dimension: Literal[2, 3] = 3
    length_d: float = bounded(4.0, 1000.0, "periodic length along the slope [d_small]")
    width_d: float | None = bounded(4.0, 1000.0, "periodic cross-slope width [d_small]; 3D only",
        default=None)
    height_d: float = bounded(2.0, 1000.0, "settled bed height above the base [d_small]")
    angle_deg: float = bounded(0.0, 60.0, "slope angle [deg]", hi_open=True)
    packing: float = bounded(0.2, 0.84, "solid fraction of the settled bed used to count grains "
        "[1] (3D: about 0.6; 2D disks: about 0.8)", default=0.6, lo_open=True)
    initial: Literal["layered", "mixed"] = Field(
        default="layered", description="'layered': large grains poured below small; 'mixed'"
    )
    base_diameter_d: float = bounded(0.5, 5.0, "diameter of the frozen base grains [d_small]",
        default=1.0)
    pour_fraction: float = bounded(0.05, 0.45, "solid fraction of the loose random deposit "
        "before pouring [1]", default=0.25)

    @model_validator(mode="after")
    def _width_matches_dimension(self) -> ChuteCell:
        if self.dimension == 3 and self.width_d is None:
            raise ValueError("width_d is required for a 3D chute (dimension: 3)")
        if self.dimension == 2 and self.width_d is not None:
            raise ValueError(f"width_d = {self.width_d} must be absent for a 2D chute")
        return self


@dataclass(frozen=True)
class ChuteGeometry(Geometry):
    length: float
    width: float  # 0 in 2D
    height: float
    base_diameter: float
    #: a flat floor under the base, where grains could fall through the base's holes
    floor_wall: bool


#: The slope below which a 3D chute comes to rest, measured with segflow's own runs.
#:
#: A bed of depth h on a rough base flows only above an angle theta_stop(h) that falls with
#: depth towards the deep-bed stopping angle (h_stop(theta) of Pouliquen 1999; for frictional
#: DEM spheres about 20 deg, Silbert et al. 2001) and, for thin beds, rises with the contact
#: friction. Neither paper gives theta_stop for segflow's grains, so it was measured: the
#: reduced chute preset (chute-coupled-ngf-reduced: 3D, linear contacts kn = 2e4, e = 0.8,
#: d_l/d_s = 1.5, mixed, c_l = 0.5, rough base) with cell.height_d 3, 5 and 10 and
#: contact.friction 0.3 and 0.5, poured for 10 and run for 100 time units at slopes 18 to
#: 28 deg in 2 deg steps; "at rest" = kinetic energy per grain below 1e-6 m_s g d_s over the
#: last 20 time units (those at rest read 1e-10 .. 1e-16; those flowing 0.02 .. 0.7).
#: Results (angle in deg: at rest / flowing), h in mean diameters d_bar = 1.25 d_s:
#:   friction 0.5: h = 8 d_bar: 18, 20 / 22, 24;   h = 4 d_bar: 24, 26 / 28
#:   friction 0.3: h = 8 d_bar: 18, 20 / 22, 24;   h = 4 d_bar: 22 / 24, 26;   h = 2.4: 24 / -
#: The table keeps, per friction, the steepest angle that came to rest at each depth.
REST_ANGLE_DEG: dict[float, tuple[tuple[float, float], ...]] = {
    0.3: ((2.4, 24.0), (4.0, 22.0), (8.0, 20.0)),
    0.5: ((4.0, 26.0), (8.0, 20.0)),
}
#: the frictions the table spans; above it the bulk friction of spheres no longer grows
#: with the contact friction (Silbert et al. 2001 and later DEM studies), so the 0.5 row
#: stands for them; below it there is no estimate (no warning)
REST_FRICTIONS = (0.3, 0.5)


def rest_angle_deg(depth_dbar: float, friction: float) -> float | None:
    """The steepest slope at which a 3D chute of this depth (in mean diameters) and contact
    friction is expected to come to rest (:data:`REST_ANGLE_DEG`), or None outside the
    measured frictions. Between measured depths linear in 1/h (h_stop's form: theta_stop
    rises as the bed thins); deeper than the deepest run, that run's angle (the deep-bed limit
    is at most it); thinner than the thinnest, the thinnest's (an underestimate: fewer
    warnings, never a false alarm from extrapolation). Between the frictions, linear."""
    lo, hi = REST_FRICTIONS
    if friction < lo:
        return None
    f = min(friction, hi)

    def at(mu: float) -> float:
        pts = REST_ANGLE_DEG[mu]
        if depth_dbar <= pts[0][0]:
            return pts[0][1]
        if depth_dbar >= pts[-1][0]:
            return pts[-1][1]
        for (h0, a0), (h1, a1) in itertools.pairwise(pts):
            if h0 <= depth_dbar <= h1:
                w = (1 / depth_dbar - 1 / h1) / (1 / h0 - 1 / h1)
                return a1 + w * (a0 - a1)
        raise AssertionError("unreachable")

    w = (f - lo) / (hi - lo)
    return (1 - w) * at(lo) + w * at(hi)


class Chute(CellType):
    kind = "chute"
    model = ChuteCell
    geometry_type = ChuteGeometry
    summary = ("periodic chute on a rough frozen base, gravity tilted to the slope angle; "
               "3D spheres or 2D disks")

    def dimension(self, cell: Any) -> int:
        return int(cell.dimension)

    def geometry(self, case: Case, gravity: float) -> ChuteGeometry:
        cell, ds = case.cell, case.grains.d_small
        dim = cell.dimension
        rcp = RCP_3D if dim == 3 else RCP_2D
        check(cell.packing <= rcp, "cell.packing", cell.packing,
              f"must not exceed random close packing ({rcp})")
        d_base = cell.base_diameter_d * ds
        # The jittered base lattice (spacing 1.1 d_b, jitter 0.049 d_b) leaves holes that pass
        # spheres below 0.7 d_b (3D, square hole at worst jitter) or disks below 0.2 d_b (2D).
        # A flat floor under the base catches grains only where they could fall through; it
        # costs ~20 % of the step time otherwise (fix wall/gran loops over every grain).
        hole = (0.7 if dim == 3 else 0.2) * d_base
        return ChuteGeometry(
            length=cell.length_d * ds,
            width=(cell.width_d or 0.0) * ds if dim == 3 else 0.0,
            height=cell.height_d * ds, base_diameter=d_base,
            floor_wall=ds * (1.0 - case.grains.spread) <= hole)

    def bulk(self, case: Case, geom: Geometry, gravity: float) -> Bulk:
        assert isinstance(geom, ChuteGeometry)
        cell = case.cell
        bed = geom.length * geom.height * (geom.width if cell.dimension == 3 else 1.0)
        p = case.grains.density * cell.packing * gravity * geom.height * math.cos(
            math.radians(cell.angle_deg))
        return Bulk(solid=cell.packing * bed, expected_pressure=p,
                    char_velocity=math.sqrt(gravity * case.grains.d_small))

    def frozen_species(self, case: Case, geom: Geometry) -> list[dict[str, Any]]:
        assert isinstance(geom, ChuteGeometry)
        return [base_species(case, geom.base_diameter)]

    def initial_grains(self, case: Case, derived: Derived,
                       rng: np.random.Generator) -> InitialGrains:
        from segflow.packing import Footprint

        geom = derived.geometry
        assert isinstance(geom, ChuteGeometry)
        dim = case.cell.dimension
        d_small, d_large = class_diameters(case, rng, derived.n_small, derived.n_large)
        horiz_hi = (geom.length, geom.width) if dim == 3 else (geom.length,)
        fp = Footprint(lo=(0.0,) * (dim - 1), hi=horiz_hi, periodic=True)
        parts_pos, parts_d, parts_t, ztop = poured_bed(
            case, rng, d_small, d_large, fp, d_base=geom.base_diameter, rough=True, dim=dim)
        pos = np.vstack(parts_pos)
        if dim == 2:
            pos = np.column_stack([pos, np.zeros(len(pos))])
        hi = [geom.length, geom.width, ztop] if dim == 3 else [geom.length, ztop, 0.5]
        lo = [0.0, 0.0, 0.0] if dim == 3 else [0.0, 0.0, -0.5]
        return InitialGrains(pos=pos, diam=np.concatenate(parts_d),
                             type=np.concatenate(parts_t),
                             box={"lo": lo, "hi": hi, "tilt": None})

    def gravity_vector(self, case: Case, gmag: float) -> tuple[float, float, float]:
        return tilted_gravity(gmag, case.cell.angle_deg, case.cell.dimension)

    def warnings(self, case: Case, derived: Derived) -> list[str]:
        """A 3D chute at or below the slope at which segflow's measured chutes of its depth
        and friction came to rest (:func:`rest_angle_deg`) would run to rest, not flow."""
        cell, g = case.cell, case.grains
        if cell.dimension != 3:
            return []  # not measured for disks
        fl = g.volume_fractions["large"]
        dbar = (1 - fl) + fl * g.size_ratio  # in d_small
        depth = cell.height_d / dbar
        rest = rest_angle_deg(depth, case.contact.friction)
        if rest is None or cell.angle_deg > rest:
            return []
        return [f"case {case.name}: cell.angle_deg = {cell.angle_deg:g} is at or below "
                f"{rest:.1f} deg, the slope at which segflow's measured chutes of this depth "
                f"({cell.height_d:g} d_small = {depth:.1f} mean diameters) and contact "
                f"friction {case.contact.friction:g} came to rest: expect it to stop, not "
                "flow (steepen the slope or deepen the bed; segflow.cells.chute."
                "REST_ANGLE_DEG says how this was measured)"]

    def bed_normal(self, case: Case) -> str | None:
        """z normal to the base in 3D, y in 2D (the box is bounded along it: ``fm``)."""
        return "z" if case.cell.dimension == 3 else "y"

    def domain(self, case: Case, geom: Geometry, dmax: float
               ) -> tuple[tuple[float, float, float], str]:
        """The base (length x width) and the height; the height is never split among ranks
        (the bed's density varies along it), nor the 2D chute's one-grain-thick z."""
        assert isinstance(geom, ChuteGeometry)
        if case.cell.dimension == 3:
            return (geom.length, geom.width, geom.height), "* * 1"
        return (geom.length, geom.height, 1.0), "* 1 1"

    def drive(self, case: Case, derived: Derived) -> Drive:
        assert isinstance(derived.geometry, ChuteGeometry)
        return gravity_drive(case, derived.gravity, derived.geometry.height, 0.0)

    def bed_floor(self, case: Case, geom: Geometry) -> float:
        assert isinstance(geom, ChuteGeometry)
        return BASE_TOP * geom.base_diameter

    def flow_bounds(self, case: Case | None, geom: Geometry | None) -> FlowBounds | None:
        """Along the bed normal from the rough base's mean top (a wall) to the free surface."""
        if case is None or not isinstance(geom, ChuteGeometry):
            return None
        normal = self.bed_normal(case)
        assert normal is not None
        return FlowBounds("profile", normal, self.bed_floor(case, geom),
                          why="the rough base's mean top")

    def context(self, case: Case, derived: Derived, box: dict[str, Any]) -> dict[str, Any]:
        cell = case.cell
        geom = derived.geometry
        assert isinstance(geom, ChuteGeometry)
        th = math.radians(cell.angle_deg)
        if cell.dimension == 3:
            slope = f"{math.sin(th)!r} 0.0 {-math.cos(th)!r}"
        else:
            slope = f"{math.sin(th)!r} {-math.cos(th)!r} 0.0"
        return {"dimension": cell.dimension, "angle_deg": cell.angle_deg,
                "floor_wall": geom.floor_wall, "slope_vector": slope}


CELL = Chute()
