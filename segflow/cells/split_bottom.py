"""Split-bottom cell (Fenistein & van Hecke 2003) with gravity, as the continuum solves it.

A cylinder of radius ``R`` filled to depth ``H`` about the z axis: the outer wall and the bottom
ring ``r > R_s`` turn at ``Omega``, the central disc ``r < R_s`` is fixed; free surface on top
(:func:`continuum.ngf.split_bottom` solves the same geometry). Rough walls as in the annular
cell: the bottom is a monolayer of frozen grains on concentric circles (:func:`split_base`),
split at ``R_s`` into a fixed disc (type 3) and a ring that turns rigidly with the outer
wall's grains (type 4, ``fix move rotate``), in front of flat backstops (a floor under the
base, a cylinder behind the wall grains turning with them). The circles keep the gap at the
split constant as the ring turns: a Cartesian base cut along the split would open holes a
grain falls into and close them on it. The shear band starts at the split on the bottom and
widens and moves inward as it rises (Fenistein & van Hecke 2003).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from pydantic import model_validator

from segflow.cells import _rotating as rot
from segflow.cells.base import Geometry, base_species, class_diameters, poured_bed
from segflow.schema import Model, bounded

if TYPE_CHECKING:
    from segflow.case import Case, Derived
    from segflow.cells.base import InitialGrains


class SplitBottomCell(Model):
    """Split-bottom cell: fixed central disc, turning bottom ring and outer wall, free top."""

    kind: Literal["split_bottom"]
    radius_d: float = bounded(4.0, 500.0, "radius R of the outer cylinder [d_small]")
    split_radius_d: float = bounded(1.0, 500.0, "radius R_s of the fixed central disc, where the "
        "bottom splits [d_small]")
    height_d: float = bounded(2.0, 500.0, "settled fill height H [d_small]")
    wall_froude: float = bounded(0.0, 20.0, "outer-wall speed R Omega / sqrt(g d_small) [1]",
        default=0.5, lo_open=True)
    packing: rot.Packing
    pour_fraction: rot.PourFraction
    initial: rot.Initial

    @model_validator(mode="after")
    def _split_inside(self) -> SplitBottomCell:
        if self.split_radius_d >= self.radius_d - 2.0:
            raise ValueError(
                f"split_radius_d = {self.split_radius_d} must be smaller than radius_d = "
                f"{self.radius_d} by more than 2 small diameters"
            )
        return self


# deliberate: each cell declares its own section, record and protocol fields (schema order)
@dataclass(frozen=True)
class SplitBottomGeometry(Geometry):
    radius: float
    split_radius: float
    height: float
    omega: float
    #: speed of the outer wall, R Omega
    wall_speed: float
    wall_grain_diameter: float


def split_base(rng: np.random.Generator, split_radius: float, outer: float, d: float
               ) -> tuple[np.ndarray, np.ndarray]:
    """Base grains of diameter ``d`` on concentric circles, split at ``split_radius``.

    Circles every ``1.1 d`` outward and inward from ``split_radius +- 0.55 d`` (so the gap at
    the split is 0.1 d, whatever the ring's angle), up to ``outer`` (the last centre) and down
    to the axis (a grain at the centre when the innermost circle would be smaller than ``d``);
    along each circle grains at equal angles, at least ``1.1 d`` apart, with a random phase;
    heights jittered in ``[d/2, 3d/4]``. Returns ``(centres (n, 3), turning (n,) bool)``.
    """
    radii_out = split_radius + 0.55 * d + 1.1 * d * np.arange(
        max(int((outer - split_radius - 0.55 * d) // (1.1 * d)) + 1, 0))
    radii_in = split_radius - 0.55 * d - 1.1 * d * np.arange(
        max(int((split_radius - 0.55 * d) // (1.1 * d)) + 1, 0))
    pos, turning = [], []
    for rho, moving in [(r, False) for r in radii_in] + [(r, True) for r in radii_out]:
        ring = rot.circle(rng, rho, d) if rho >= 0.55 * d else None
        if ring is not None:
            pos.append(ring)
            turning.append(np.full(len(ring), moving))
    inner = min((r for r in radii_in if r >= 0.55 * d), default=split_radius)
    if inner > 1.6 * d or not len(radii_in):  # close the hole on the axis
        pos.append(np.zeros((1, 3)))
        turning.append(np.zeros(1, bool))
    return rot.base_heights(rng, np.vstack(pos), d), np.concatenate(turning)


class SplitBottom(rot.TurningCell):
    kind = "split_bottom"
    model = SplitBottomCell
    geometry_type = SplitBottomGeometry
    summary = ("split-bottom cell (Fenistein & van Hecke 2003): fixed central disc, bottom ring "
               "and outer cylinder turning together, rough walls and bottom, free top")
    radii = (("radius", "radius_d"), ("split_radius", "split_radius_d"))
    turning = "radius"

    def frozen_species(self, case: Case, geom: Geometry) -> list[dict[str, Any]]:
        return [base_species(case, case.grains.d_small),
                rot.turning_wall_species(case, case.grains.d_small, "turning_wall")]

    def initial_grains(self, case: Case, derived: Derived,
                       rng: np.random.Generator) -> InitialGrains:
        from segflow.packing import Footprint

        geom = derived.geometry
        assert isinstance(geom, SplitBottomGeometry)
        d_small, d_large = class_diameters(case, rng, derived.n_small, derived.n_large)
        R = geom.radius
        face = rot.WALL_FACE * geom.wall_grain_diameter

        def disc(xy: np.ndarray, r: float) -> np.ndarray:
            return np.hypot(xy[:, 0], xy[:, 1]) < R - face - r

        fp = Footprint(lo=(-R, -R), hi=(R, R), periodic=False, mask=disc)
        base, turning = split_base(rng, geom.split_radius, R - face - 0.5 * case.grains.d_small,
                                   case.grains.d_small)
        *parts, ztop = poured_bed(case, rng, d_small, d_large, fp, d_base=case.grains.d_small,
                                  rough=True, dim=3, base=base)
        parts[2][0] = np.where(turning, 4, 3)
        rot.add_wall_ring(rng, parts, R, geom.wall_grain_diameter, ztop, 4)
        return rot.cylinder_grains(case, parts, R, geom.wall_grain_diameter, ztop)

    def wall_faces(self, geom: Geometry) -> tuple[float, float]:
        """From the axis (a mirror, no wall) to the outer wall grains' fronts."""
        assert isinstance(geom, SplitBottomGeometry)
        return (0.0, geom.radius - 0.5 * geom.wall_grain_diameter)

    def context(self, case: Case, derived: Derived, box: dict[str, Any]) -> dict[str, Any]:
        geom = derived.geometry
        assert isinstance(geom, SplitBottomGeometry)
        return {"radius": geom.radius, "split_radius": geom.split_radius,
                "outer_backstop": geom.radius + 0.5 * geom.wall_grain_diameter,
                **rot.rotation_context(geom.omega, box)}


CELL = SplitBottom()
