"""How well a continuum prediction reproduces the DEM: the errors the campaign reports.

The comparison is made on the DEM's own grid and sample times (the continuum is solved from the
DEM's first profile and written at the DEM's times, :mod:`continuum.from_dem`). Three numbers:

* ``rms_c``: the root-mean-square difference of the large-grain concentration, over every
  sample after the first (the first is the shared initial condition) and every bin that holds
  grains in the DEM (``phi > 0`` and a finite concentration; empty bins above a free surface
  carry no concentration and are left out);
* ``rms_c_static``: the same error of the **no-segregation baseline**, the model that keeps the
  DEM's initial profile for ever. A segregation model earns its keep only when ``rms_c`` is
  clearly below it; the validation claim asks for a factor of two
  (:func:`postprocess.validation`'s continuum row);
* ``com_err``: the largest difference of the large grains' centre-of-mass height between the
  two, over the samples, as a fraction of the bed depth.

The velocity error compares the last DEM window against the steady flow model, relative to the
largest DEM speed (1D) or to the wall speed (annular cell).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["ConcentrationErrors", "centre_of_mass", "concentration_errors",
           "velocity_error_annular", "velocity_error_profile"]


@dataclass(frozen=True)
class ConcentrationErrors:
    """Concentration errors of a continuum prediction against the DEM (see module docstring)."""

    rms_c: float
    rms_c_static: float
    n_compared: int

    @property
    def baseline_ratio(self) -> float:
        """``rms_c / rms_c_static``: below 0.5 the model beats the no-segregation baseline 2x."""
        return self.rms_c / self.rms_c_static if self.rms_c_static > 0 else float("inf")

    def to_json(self) -> dict[str, float]:
        return asdict(self) | {"baseline_ratio": self.baseline_ratio}


def _compared(c_dem: NDArray, phi: NDArray) -> NDArray[np.bool_]:
    mask = np.isfinite(c_dem) & np.isfinite(phi) & (phi > 0)
    mask[0] = False  # the shared initial condition
    return mask


def _filled_initial(c0: NDArray) -> NDArray:
    """The DEM's first profile with empty bins filled along the last axis, as the continuum
    starts from it (:func:`continuum.calibration.fill_nan`; rows without grains become 0)."""
    from continuum.calibration import fill_nan

    flat = c0.reshape(-1, c0.shape[-1]).copy()
    for i, row in enumerate(flat):
        flat[i] = fill_nan(row) if np.isfinite(row).any() else 0.0
    return flat.reshape(c0.shape)


def concentration_errors(c_model: ArrayLike, c_dem: ArrayLike, phi: ArrayLike
                         ) -> ConcentrationErrors:
    """rms concentration error of ``c_model`` and of the no-segregation baseline, against DEM.

    All arrays have the shape ``(n_t, ...)`` (time first, then the bins of a profile or of an
    (r, z) field, height last). The baseline holds the DEM's first profile (empty bins filled
    as the continuum's initial condition fills them) at every time. Raises ``ValueError`` when
    the shapes differ, when there are fewer than two samples, when no bin holds grains or when
    the continuum is not finite where it is compared.
    """
    cm, cd, ph = (np.asarray(a, dtype=float) for a in (c_model, c_dem, phi))
    if not (cm.shape == cd.shape == ph.shape):
        raise ValueError(f"shapes differ: continuum {cm.shape}, DEM c {cd.shape}, phi {ph.shape}")
    if cd.shape[0] < 2:
        raise ValueError(f"need at least two samples in time to compare, got {cd.shape[0]}")
    mask = _compared(cd, ph)
    if not mask.any():
        raise ValueError("no bin after the first sample holds grains in the DEM (phi > 0)")
    base = np.broadcast_to(_filled_initial(cd[0]), cd.shape)
    ok = mask & np.isfinite(cm)
    if not ok[mask].all():
        raise ValueError(f"the continuum is not finite in {int((~ok[mask]).sum())} compared bins")
    rms = float(np.sqrt(np.mean((cm[mask] - cd[mask]) ** 2)))
    rms0 = float(np.sqrt(np.mean((base[mask] - cd[mask]) ** 2)))
    return ConcentrationErrors(rms_c=rms, rms_c_static=rms0, n_compared=int(mask.sum()))


def centre_of_mass(z: ArrayLike, c: ArrayLike, phi: ArrayLike) -> NDArray[np.float64]:
    """Height of the large grains' centre of mass at each time: sum(c phi z) / sum(c phi).

    ``c`` and ``phi`` are ``(n_t, n_z)`` profiles on heights ``z`` (``(n_z,)``) or ``(n_t, n_r,
    n_z)`` fields on a grid whose last axis is ``z``; empty or NaN bins weigh nothing.
    """
    c_, p_ = np.asarray(c, dtype=float), np.asarray(phi, dtype=float)
    w = np.where(np.isfinite(c_) & np.isfinite(p_), c_ * p_, 0.0)
    zz = np.broadcast_to(np.asarray(z, dtype=float), w.shape[1:])
    axes = tuple(range(1, w.ndim))
    return (w * zz).sum(axes) / w.sum(axes)


def velocity_error_profile(v_model: ArrayLike, v_dem: ArrayLike) -> float:
    """rms of the model's velocity profile against the DEM's, over the largest DEM speed.

    NaN when the model has no finite velocity (no flow model for this case).
    """
    vm, vd = np.asarray(v_model, dtype=float), np.nan_to_num(np.asarray(v_dem, dtype=float))
    if vm.shape != vd.shape:
        raise ValueError(f"velocity shapes differ: model {vm.shape}, DEM {vd.shape}")
    if not np.all(np.isfinite(vm)) or not np.any(vd):
        return float("nan")
    return float(np.sqrt(np.mean((vm - vd) ** 2)) / np.max(np.abs(vd)))


def velocity_error_annular(r: ArrayLike, omega_model: ArrayLike, omega_dem: ArrayLike,
                           phi: ArrayLike, wall_speed: float | None = None) -> float:
    """rms azimuthal-velocity error ``r (omega_model - omega_dem)`` in the bed, over the wall speed.

    The bed is the bins with ``phi`` above half its largest value where both angular velocities
    are finite; ``r`` is ``(n_r,)`` and the fields ``(n_r, n_z)``. Without ``wall_speed`` the
    largest DEM speed stands in. NaN when no bin qualifies.
    """
    r_ = np.asarray(r, dtype=float)[:, None]
    om, od, ph = (np.asarray(a, dtype=float) for a in (omega_model, omega_dem, phi))
    bed = (ph > 0.5 * np.nanmax(ph)) & np.isfinite(od) & np.isfinite(om)
    if not bed.any():
        return float("nan")
    wall = wall_speed if wall_speed else float(np.nanmax(np.abs(r_ * od)))
    return float(np.sqrt(np.mean(((om - od) * r_)[bed] ** 2)) / wall)
