"""Gravity-free Lees-Edwards uniform shear with opposing buoyancy forces (Bancroft & Johnson
2021)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from pydantic import Field

from segflow.cells.base import (
    RCP_3D,
    Bulk,
    CellType,
    Drive,
    FlowBounds,
    Geometry,
    InitialGrains,
    Scales,
    Stage,
    class_diameters,
    grain_mass,
)
from segflow.schema import Model, bounded, check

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
    box_d: float = bounded(4.0, 200.0, "side of the cubic periodic box [d_small]")
    solid_fraction: float = bounded(0.0, 1.0, "solid volume fraction Phi [1]; at most random "
        "close packing (0.64)", lo_open=True)
    shear_rate: float = bounded(0.0, 1000000.0, "imposed shear rate gamma_dot [1/time], 0 .. 1e6",
        lo_open=True)
    buoyancy: float = bounded(0.0, 100000000.0, "buoyancy parameter b: relative acceleration b_r "
        "- b_f = 2 b [length/time^2], 0 .. 1e8")
    rising: Literal["large", "small"] = Field(
        default="large", description="which species the buoyancy force pushes up (+z)"
    )
    box_tilt_flip: bool = Field(
        default=True, description="let LAMMPS flip the box when the tilt exceeds half the box"
    )


#: Critical packing fraction Phi_c against the size ratio s of equal-volume bidisperse
#: mixtures, friction 0.5 (Bancroft & Johnson 2021, table 2)
PHI_C_TABLE = ((1.0, 0.587), (1.05, 0.588), (1.11, 0.589), (1.25, 0.591), (1.43, 0.596),
               (1.67, 0.603), (2.0, 0.612))
#: uncertainty of a table 2 entry: the paper states none and prints three decimals, so the
#: rounding (half the last digit) is the least it carries
PHI_C_ERR = 0.0005
#: I ~ (Phi_c - Phi) / I_SLOPE (Bancroft & Johnson 2021 eq. 3.6, figure 3a); the slope is
#: the one this project's shear cell measured (I = 0.58 at Phi = 0.50, monodisperse, mu 0.5)
I_SLOPE = 0.15
#: the buoyancy window of Bancroft & Johnson 2021: their percolation measurements use
#: 1e-3 <= B~ <= 1e-2; outside WARN_LOW .. WARN_HIGH a case is warned about, above
#: B_TILDE_MAX (the buoyancy then drives the flow, not the shear) it is refused
B_TILDE_WARN_LOW = 1e-4
B_TILDE_WARN_HIGH = 1e-1
B_TILDE_MAX = 1.0


def critical_fraction(size_ratio: float) -> float:
    """Phi_c of Bancroft & Johnson 2021 table 2, linear in s between its entries.

    ``size_ratio`` is d_r/d_f or its inverse (an equal-volume mixture is symmetric in the two).
    The table covers 1 <= s <= 2; outside it Phi_c is unknown and a ``ValueError`` names the
    range (no extrapolation: a guessed Phi_c would move every B~ and the pressure exponent).
    """
    s = max(size_ratio, 1.0 / size_ratio) if size_ratio > 0 else size_ratio
    xs, ys = zip(*PHI_C_TABLE, strict=True)
    if not (math.isfinite(s) and xs[0] <= s <= xs[-1]):
        raise ValueError(f"size ratio {size_ratio:g}: Phi_c of Bancroft & Johnson 2021 "
                         f"table 2 is known for {xs[0]:g} <= s <= {xs[-1]:g} only")
    return float(np.interp(s, xs, ys))


def scaled_buoyancy(B: float, solid_fraction: float, phi_c: float) -> float | None:
    """B~ = B (Phi_c - Phi)^(7/4) (Bancroft & Johnson 2021 eq. 3.4); None at or above Phi_c,
    where the scaling is undefined."""
    gap = phi_c - solid_fraction
    return B * gap**1.75 if gap > 0 else None


def inertial_number_estimate(solid_fraction: float, size_ratio: float) -> float:
    """I from Phi_c - Phi ~ I_SLOPE * I (at least 0.01: near and above Phi_c I is small)."""
    return max((critical_fraction(size_ratio) - solid_fraction) / I_SLOPE, 0.01)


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
    #: B = b_r / (d_bar gamma_dot^2) (eq. 3.2) with the volume-weighted mean diameter
    #: d_bar = phi_r d_r + phi_f d_f (eq. 3.14); None where no shear rate is known
    B: float | None = None
    #: B~ = B (Phi_c - Phi)^(7/4) (eq. 3.4); None at or above Phi_c, where it is undefined
    B_tilde: float | None = None
    phi_c: float | None = None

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

    def window(self) -> str | None:
        """Why this buoyancy lies outside Bancroft & Johnson's window (None when inside)."""
        if self.B_tilde is None:
            return (f"solid fraction at or above Phi_c = {self.phi_c:g}: B~ = B (Phi_c - "
                    "Phi)^(7/4) is undefined, the flow is not in the inertial regime of "
                    "Bancroft & Johnson 2021")
        if not B_TILDE_WARN_LOW <= self.B_tilde <= B_TILDE_WARN_HIGH:
            return (f"buoyancy B~ = {self.B_tilde:.3g} (b = {self.b:g}, B = {self.B:.3g}) lies "
                    f"outside {B_TILDE_WARN_LOW:g} .. {B_TILDE_WARN_HIGH:g}; Bancroft & "
                    "Johnson 2021 measure percolation at 1e-3 <= B~ <= 1e-2 (weaker: noise; "
                    "stronger: the buoyancy changes the shear flow)")
        return None


class Shear(CellType):
    kind = "shear_cell"
    model = ShearCell
    geometry_type = ShearGeometry
    has_gravity = False
    summary = ("gravity-free Lees-Edwards uniform shear of a triclinic periodic box with "
               "opposing buoyancy forces on the two species (Bancroft & Johnson 2021)")

    def geometry(self, case: Case, gravity: float) -> ShearGeometry:
        cell, g = case.cell, case.grains
        check(cell.solid_fraction <= RCP_3D, "cell.solid_fraction", cell.solid_fraction,
              f"must not exceed random close packing of spheres ({RCP_3D})")
        s_max = PHI_C_TABLE[-1][0]
        check(g.size_ratio <= s_max, "grains.size_ratio", g.size_ratio,
              f"the shear cell needs Phi_c, which Bancroft & Johnson 2021 table 2 gives for "
              f"1 <= s <= {s_max:g}")
        check(cell.box_d * g.d_small >= 4.0 * g.d_large, "cell.box_d", cell.box_d,
              f"the box must be at least 4 large diameters wide (>= {4 * g.size_ratio:g})")
        return ShearGeometry(box=cell.box_d * g.d_small)

    def bulk(self, case: Case, geom: Geometry, gravity: float) -> Bulk:
        assert isinstance(geom, ShearGeometry)
        cell, g = case.cell, case.grains
        I_est = inertial_number_estimate(cell.solid_fraction, g.size_ratio)
        fs, fl = g.volume_fractions["small"], g.volume_fractions["large"]
        d_mean = fs * g.d_small + fl * g.d_large
        return Bulk(solid=cell.solid_fraction * geom.box**3,
                    expected_pressure=g.density * (cell.shear_rate * d_mean / I_est) ** 2,
                    char_velocity=cell.shear_rate * g.d_small)

    def flowing_species_extra(self, case: Case, name: str) -> dict[str, Any]:
        return {"rising": name == case.cell.rising}

    def bed_normal(self, case: Case) -> str | None:
        """None: no gravity, no base; the box is periodic in every direction (z, the shear
        gradient, wraps), so a centre of mass along it is no height."""
        return None

    def domain(self, case: Case, geom: Geometry, dmax: float
               ) -> tuple[tuple[float, float, float], str]:
        """The periodic cube, split by LAMMPS's own choice."""
        assert isinstance(geom, ShearGeometry)
        return (geom.box, geom.box, geom.box), "* * *"

    forcing = "cell.shear_rate"

    def drive(self, case: Case, derived: Derived) -> Drive:
        """The shear speed across the box and the buoyancy's work over it; the buoyancy's
        pressure across the box ``rho Phi b L``."""
        cell, geom = case.cell, derived.geometry
        assert isinstance(geom, ShearGeometry)
        v, b, L = cell.shear_rate * geom.box, cell.buoyancy, geom.box
        return Drive(energy=v**2 + b * L,
                     pressure=case.grains.density * cell.solid_fraction * b * L,
                     text=f"cell.shear_rate = {cell.shear_rate:g}, cell.buoyancy = {b:g}")

    def flow_bounds(self, case: Case | None, geom: Geometry | None) -> FlowBounds:
        """The whole periodic depth (z, the shear gradient) of the sheared box; it needs
        neither the case nor its geometry record."""
        return FlowBounds("profile", "z", None, periodic=True, free_surface=False,
                          why="the periodic depth of the sheared box")

    def scales(self, case: Case) -> Scales:
        """Shear units: times in strains ``1 / gdot``, velocities ``gdot d_s``, stresses
        ``rho d_s^2 gdot^2``, energies ``m_s (gdot d_s)^2``."""
        gd, d, rho = case.cell.shear_rate, case.grains.d_small, case.grains.density
        return Scales(length=d, time=1.0 / gd, velocity=gd * d, stress=rho * (gd * d) ** 2,
                      energy=grain_mass(d, rho) * (gd * d) ** 2, time_unit="strains",
                      time_label="strain γ̇t")

    def buoyancy(self, case: Case, n_small: int, n_large: int) -> Buoyancy:
        """The buoyancy of the seeded grains (their diameters are the seed's first draws)."""
        cell = case.cell
        d_small, d_large = class_diameters(case, np.random.default_rng(case.run.seed),
                                           n_small, n_large)
        vol = {"small": float((d_small**3).sum()), "large": float((d_large**3).sum())}
        falling = "small" if cell.rising == "large" else "large"
        g = case.grains
        phi_r = g.volume_fractions[cell.rising]
        b = Buoyancy.from_masses(cell.buoyancy, cell.rising, phi_r, vol[cell.rising],
                                 vol[falling])
        d = {"small": g.d_small, "large": g.d_large}
        d_bar = phi_r * d[cell.rising] + (1.0 - phi_r) * d[falling]
        B = b.acceleration[cell.rising] / (d_bar * cell.shear_rate**2)
        phi_c = critical_fraction(g.size_ratio)
        return dataclasses.replace(b, B=B, phi_c=phi_c,
                                   B_tilde=scaled_buoyancy(B, cell.solid_fraction, phi_c))

    def extra(self, case: Case, n_small: int, n_large: int) -> dict[str, Any]:
        b = self.buoyancy(case, n_small, n_large)
        check(b.B_tilde is None or b.B_tilde <= B_TILDE_MAX, "cell.buoyancy", case.cell.buoyancy,
              f"gives B~ = B (Phi_c - Phi)^(7/4) = {b.B_tilde or 0:.3g} (B = {b.B or 0:.3g}, "
              f"Phi_c = {b.phi_c}): above {B_TILDE_MAX:g} the buoyancy drives the flow instead "
              "of the shear; Bancroft & Johnson 2021 work at 1e-3 <= B~ <= 1e-2")
        return {"rising_fraction": b.rising_fraction, "buoyancy_nominal": b.nominal,
                "buoyancy_acceleration": b.acceleration, "shear_rate": case.cell.shear_rate,
                "buoyancy_B": b.B, "buoyancy_B_tilde": b.B_tilde, "critical_fraction": b.phi_c,
                "inertial_number_estimate": inertial_number_estimate(
                    case.cell.solid_fraction, case.grains.size_ratio)}

    def warnings(self, case: Case, derived: Derived) -> list[str]:
        b = self.buoyancy(case, derived.n_small, derived.n_large)
        msg = b.window()
        return [] if msg is None else [f"case {case.name}: {msg}"]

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
