"""Gravity-free Lees-Edwards uniform shear with opposing buoyancy forces (Bancroft & Johnson
2021)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np
from pydantic import Field

from segflow.cells.base import (
    RCP_3D,
    Bulk,
    CellType,
    Geometry,
    InitialGrains,
    Stage,
    class_diameters,
)
from segflow.schema import Model, check

if TYPE_CHECKING:
    from segflow.case import Case, Derived


class ShearCell(Model):
    """Gravity-free Lees-Edwards uniform shear with opposing 'buoyancy' forces.

    Flow along x, velocity gradient along z (shear in the x-z plane), buoyancy along z.
    The rising species gets ``b_r = +2 b (1 - phi_r)``, the falling one
    ``b_f = -2 b (1 - phi_f)`` (Bancroft & Johnson 2021, section 2), applied from the
    realised species masses so that the net force is zero exactly.
    """

    kind: Literal["shear_cell"]
    box_d: Annotated[float, Field(ge=4.0, le=200.0)] = Field(
        description="side of the cubic periodic box [d_small]"
    )
    solid_fraction: Annotated[float, Field(gt=0.0, le=1.0)] = Field(
        description="solid volume fraction Phi [1]; at most random close packing (0.64)"
    )
    shear_rate: Annotated[float, Field(gt=0.0, le=1e6)] = Field(
        description="imposed shear rate gamma_dot [1/time], 0 .. 1e6"
    )
    buoyancy: Annotated[float, Field(ge=0.0, le=1e8)] = Field(
        description="buoyancy parameter b: relative acceleration b_r - b_f = 2 b "
        "[length/time^2], 0 .. 1e8"
    )
    rising: Literal["large", "small"] = Field(
        default="large", description="which species the buoyancy force pushes up (+z)"
    )
    box_tilt_flip: bool = Field(
        default=True, description="let LAMMPS flip the box when the tilt exceeds half the box"
    )


@dataclass(frozen=True)
class ShearGeometry(Geometry):
    box: float


@dataclass(frozen=True)
class Buoyancy:
    """The buoyancy accelerations of the two species (Bancroft & Johnson 2021, section 2).

    ``nominal`` uses the volume fractions of the description, ``b_r = 2 b (1 - phi_r)``,
    ``b_f = -2 b phi_r``; ``acceleration`` the realised species masses of the seeded grains,
    ``b_r = 2 b M_f / M``, ``b_f = -2 b M_r / M``, so that ``sum(m b) = 0`` exactly. The
    engine script applies ``acceleration``; the post-processing reads it back.
    """

    b: float
    rising: str
    falling: str
    rising_fraction: float
    nominal: dict[str, float]
    acceleration: dict[str, float]

    @classmethod
    def from_masses(cls, b: float, rising: str, rising_fraction: float,
                    mass_rising: float, mass_falling: float) -> Buoyancy:
        falling = "small" if rising == "large" else "large"
        total = mass_rising + mass_falling
        return cls(
            b=b, rising=rising, falling=falling, rising_fraction=rising_fraction,
            nominal={rising: 2 * b * (1 - rising_fraction), falling: -2 * b * rising_fraction},
            acceleration={rising: 2.0 * b * mass_falling / total,
                          falling: -2.0 * b * mass_rising / total})


class Shear(CellType):
    kind = "shear_cell"
    model = ShearCell
    geometry_type = ShearGeometry
    template = "shear_cell"
    has_gravity = False
    summary = ("gravity-free Lees-Edwards uniform shear of a triclinic periodic box with "
               "opposing buoyancy forces on the two species (Bancroft & Johnson 2021)")

    def geometry(self, case: Case, gravity: float) -> ShearGeometry:
        cell, g = case.cell, case.grains
        check(cell.solid_fraction <= RCP_3D, "cell.solid_fraction", cell.solid_fraction,
              f"must not exceed random close packing of spheres ({RCP_3D})")
        check(cell.box_d * g.d_small >= 4.0 * g.d_large, "cell.box_d", cell.box_d,
              f"the box must be at least 4 large diameters wide (>= {4 * g.size_ratio:g})")
        return ShearGeometry(box=cell.box_d * g.d_small)

    def bulk(self, case: Case, geom: Geometry, gravity: float) -> Bulk:
        assert isinstance(geom, ShearGeometry)
        cell, g = case.cell, case.grains
        # Inertial-number estimate from Bancroft & Johnson 2021 eq. (3.6):
        # Phi_c - Phi ~ 0.4 I (mu = 0.5); only used for the stiffness ratio estimate.
        I_est = max((0.587 - cell.solid_fraction) / 0.4, 0.01)
        fs, fl = g.volume_fractions["small"], g.volume_fractions["large"]
        d_mean = fs * g.d_small + fl * g.d_large
        return Bulk(solid=cell.solid_fraction * geom.box**3,
                    expected_pressure=g.density * (cell.shear_rate * d_mean / I_est) ** 2,
                    char_velocity=cell.shear_rate * g.d_small)

    def flowing_species_extra(self, case: Case, name: str) -> dict[str, Any]:
        return {"rising": name == case.cell.rising}

    def buoyancy(self, case: Case, n_small: int, n_large: int) -> Buoyancy:
        """The buoyancy of the seeded grains (their diameters are the seed's first draws)."""
        cell = case.cell
        d_small, d_large = class_diameters(case, np.random.default_rng(case.run.seed),
                                           n_small, n_large)
        vol = {"small": float((d_small**3).sum()), "large": float((d_large**3).sum())}
        falling = "small" if cell.rising == "large" else "large"
        return Buoyancy.from_masses(cell.buoyancy, cell.rising,
                                    case.grains.volume_fractions[cell.rising],
                                    vol[cell.rising], vol[falling])

    def extra(self, case: Case, n_small: int, n_large: int) -> dict[str, Any]:
        b = self.buoyancy(case, n_small, n_large)
        return {"rising_fraction": b.rising_fraction, "buoyancy_nominal": b.nominal,
                "buoyancy_acceleration": b.acceleration, "shear_rate": case.cell.shear_rate}

    def stages(self, settle_steps: int, run_steps: int) -> tuple[Stage, ...]:
        return (Stage("compress", max(settle_steps // 2, 1)), Stage("shear", settle_steps),
                Stage("production", run_steps))

    def initial_grains(self, case: Case, derived: Derived,
                       rng: np.random.Generator) -> InitialGrains:
        from segflow.packing import cubic_lattice

        d_small, d_large = class_diameters(case, rng, derived.n_small, derived.n_large)
        diam = np.concatenate([d_small, d_large])
        types = np.concatenate([np.ones(len(d_small), int), np.full(len(d_large), 2)])
        pos, side = cubic_lattice(rng, diam)
        box = {"lo": [0.0, 0.0, 0.0], "hi": [side] * 3, "tilt": [0.0, 0.0, 0.0]}
        return InitialGrains(pos=pos, diam=diam, type=types, box=box)

    def context(self, case: Case, derived: Derived, box: dict[str, Any]) -> dict[str, Any]:
        cell = case.cell
        geom = derived.geometry
        assert isinstance(geom, ShearGeometry)
        acc = derived.extra["buoyancy_acceleration"]
        falling = "small" if cell.rising == "large" else "large"
        return {
            "box": geom.box, "shear_rate": cell.shear_rate, "buoyancy": cell.buoyancy,
            "b_rising": acc[cell.rising], "b_falling": acc[falling],
            "rising_type": 1 if cell.rising == "small" else 2,
            "falling_type": 2 if cell.rising == "small" else 1,
            "flip": cell.box_tilt_flip,
            "compress_steps": derived.stage_steps("compress"),
        }


CELL = Shear()
