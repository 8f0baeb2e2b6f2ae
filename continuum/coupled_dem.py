"""The coupled axisymmetric model against the DEM: :func:`continuum.coupled.coupled_annular` /
:func:`~continuum.coupled.coupled_split_bottom` started from a DEM case's first window of
c(r, z) and compared with its later windows.

:func:`coupled_comparison` takes the DEM's annular (r, z) fields (as
:func:`postprocess.read_fields` gives them: ``t``, ``r_edges``, ``z_edges``, ``c_large`` and
``omega`` ``(n_t, n_r, n_z)``) and

1. sets the model domain to the DEM grid: ``r`` between the first and last radial edges (the
   wall grains' faces; the axis for a split-bottom cell), ``z`` from the lowest edge (the rough
   base's top, the model's ``z = 0``) to the bed top; the model grid refines each DEM bin into
   ``refine x refine`` cells and its results are volume-averaged back onto the DEM bins, which
   keeps the mass :math:`\\int c\\,dV` exactly;
2. calibrates a Navier slip length at each turning or fixed side wall from the DEM's first
   radial layer (:func:`continuum.slip.calibrate_slip_length`: the layer's mean speed over the
   steady windows against the wall's, with the wall shear rate :math:`r\\,\\partial_r\\omega`
   from the first two layers, one sample per height); a wall whose fit is negative or
   undefined gets no slip and says so in ``slip_notes``; the bottom has no slip (rough base);
3. runs the coupled model with :class:`~continuum.fluxes.GeneralizedFlux` at the DEM's sample
   times and compares c(r, z, t), the final :math:`v_\\theta(r, z)` against the DEM's time-mean
   over the steady windows (:func:`continuum.slip.velocity_comparison`: cells within one grain
   of a wall and the bulk one grain or more away, relative to the wall speed) and the
   large-grain centroid :math:`(\\bar r, \\bar z)(t) = \\int c\\,(r, z)\\,dV / \\int c\\,dV`
   (:math:`dV = r\\,dr\\,dz`);
4. sets :math:`C_{\\rm sr}` (no published value): from the DEM's radial centroid drift
   :math:`\\Delta\\bar r(t) = \\bar r(t) - \\bar r(0)`, a one-parameter weighted least-squares
   fit :math:`\\min_C \\sum_t (\\Delta\\bar r_{\\rm model}(t; C) - \\Delta\\bar r_{\\rm DEM}(t))^2`
   (bracketed on the sweep values, expanded upward while the best value is the largest, then
   refined by secant Gauss-Newton steps from the best two values), with its standard error
   :math:`\\sigma_C = \\sigma/\\sqrt{\\sum_t(\\partial\\Delta\\bar r_{\\rm model}/\\partial C)^2}`;
   :math:`\\sigma` is the larger of the DEM centroid noise (given as ``noise_r``, or estimated
   from the second differences of :math:`\\bar r` between windows,
   :math:`\\mathrm{std}(\\delta^2\\bar r)/\\sqrt6`, blind to a linear drift but not to a
   curved one, so it overstates the noise early in a run) and the fit's residual scatter
   :math:`\\sqrt{\\chi^2_{\\min}/(n-1)}`. The drift is *resolved* when the DEM's final drift
   and the model's response over the sweep both exceed twice the drift's uncertainty
   :math:`\\sqrt2\\sigma` and the fit exceeds twice its error; otherwise the main run uses
   ``C_sr = 0`` (the radial term is not switched on without evidence), ``C_sr`` keeps the fit
   (if any) for the record, and ``sensitivity`` holds the results at every sweep value.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from continuum.coupled import coupled_annular, coupled_split_bottom
from continuum.errors import ParameterError, check_positive
from continuum.fluxes import GeneralizedFlux
from continuum.from_dem import dem_case
from continuum.rheology import DEFAULT_PARAMS, NGFParams
from continuum.slip import calibrate_slip_length, velocity_comparison, wall_distance_annular

FloatArray = NDArray[np.float64]

__all__ = ["CoupledComparison", "CoupledModel", "CoupledSetup", "CsrFit", "ModelRun",
           "centroid", "compare_runs", "coupled_comparison", "fit_C_sr", "fit_slip", "prepare"]

GEOMETRIES = ("annular", "split_bottom")


@dataclass(frozen=True)
class ModelRun:
    """One coupled run on the DEM grid: ``c`` ``(n_t, n_r, n_z)``, final ``v_theta``
    ``(n_r, n_z)``, centroid displacements ``dr``, ``dz`` ``(n_t,)`` and their errors against
    the DEM (``errors``: ``rms_c`` over the windows after the first, ``centroid_r_err``,
    ``centroid_z_err`` = max over t of |model - DEM| displacement)."""

    C_sr: float
    c: FloatArray
    v_theta: FloatArray
    dr: FloatArray
    dz: FloatArray
    errors: dict[str, float]
    mass_drift: float


@dataclass(frozen=True)
class CoupledComparison:
    """Result of :func:`coupled_comparison` (all lengths in the fields' units).

    ``fit`` is the C_sr step's :class:`CsrFit`: the main run (``run``, at the calibrated
    ``C_sr``, or at 0 when unresolved), ``C_sr``/``C_sr_err`` (NaN when unresolved), whether it
    is ``resolved`` and the ``reason``; ``sensitivity`` the runs of the sweep; ``dem`` holds the
    DEM's ``c``, ``v_theta``, ``dr``, ``dz``, ``noise_r``.
    """

    geometry: str
    t: FloatArray
    r: FloatArray
    z: FloatArray
    fit: CsrFit
    sensitivity: tuple[ModelRun, ...]
    slip_length: dict[str, float]
    slip_notes: dict[str, str]
    velocity: dict[str, float]
    dem: dict[str, Any] = field(repr=False)
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def run(self) -> ModelRun:
        """The main run (the fit's)."""
        return self.fit.main

    def summary(self) -> dict[str, Any]:
        """Flat JSON-ready numbers: errors of the main run, C_sr and the sensitivity."""
        return {
            "geometry": self.geometry,
            "C_sr": self.fit.C_sr,
            "C_sr_err": self.fit.C_sr_err,
            "C_sr_used": self.run.C_sr,
            "C_sr_resolved": self.fit.resolved,
            "C_sr_reason": self.fit.reason,
            "slip_length": dict(self.slip_length),
            "slip_notes": dict(self.slip_notes),
            **{f"v_{k}": v for k, v in self.velocity.items()},
            **self.run.errors,
            "mass_drift": self.run.mass_drift,
            "centroid_dr_dem": self.dem["dr"].tolist(),
            "centroid_dz_dem": self.dem["dz"].tolist(),
            "centroid_dr_model": self.run.dr.tolist(),
            "centroid_dz_model": self.run.dz.tolist(),
            "centroid_noise_r": self.dem["noise_r"],
            "sensitivity": [
                {"C_sr": s.C_sr, "dr_final": float(s.dr[-1]), "dz_final": float(s.dz[-1]),
                 **s.errors}
                for s in self.sensitivity
            ],
        }


def _volumes(r_edges: FloatArray, z_edges: FloatArray) -> FloatArray:
    """Cell volumes per radian, r dr dz integrated exactly: (r1^2 - r0^2)/2 * dz."""
    return 0.5 * np.diff(r_edges**2)[:, None] * np.diff(z_edges)[None, :]


def centroid(
    c: FloatArray, r_edges: FloatArray, z_edges: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Large-grain centroid ``(r_bar, z_bar)`` of ``c`` ``(..., n_r, n_z)``, c uniform in each
    cell: moments of :math:`r\\,dr\\,dz` integrated exactly per cell (NaN cells left out)."""
    V = _volumes(r_edges, z_edges)
    Mr = (np.diff(r_edges**3) / 3.0)[:, None] * np.diff(z_edges)[None, :]
    Mz = 0.5 * np.diff(r_edges**2)[:, None] * (0.5 * np.diff(z_edges**2))[None, :]
    w = np.where(np.isfinite(c), c, 0.0)
    m = (w * V).sum((-2, -1))
    return (w * Mr).sum((-2, -1)) / m, (w * Mz).sum((-2, -1)) / m


def _fill(a: FloatArray, V: FloatArray) -> FloatArray:
    """NaN cells of a 2D field get the volume-weighted mean of the finite ones."""
    a = np.array(a, float)
    ok = np.isfinite(a)
    if not ok.any():
        raise ParameterError("c_large[0]", "all NaN", "the first window needs finite cells")
    a[~ok] = float((a[ok] * V[ok]).sum() / V[ok].sum())
    return a


def _uniform(name: str, edges: FloatArray) -> None:
    e = np.asarray(edges, float)
    if e.ndim != 1 or e.size < 3 or np.any(np.diff(e) <= 0):
        raise ParameterError(name, e, "increasing bin edges, at least 2 bins")
    h = np.diff(e)
    if np.ptp(h) > 1e-8 * h.mean():
        raise ParameterError(name, e, "uniform bins (the model grid refines them)")


def _coarsen(a: FloatArray, m: int, Vm: FloatArray) -> FloatArray:
    """Volume average of model cells ``(..., m n_r, m n_z)`` onto the DEM bins."""
    nr, nz = a.shape[-2] // m, a.shape[-1] // m
    lead = a.shape[:-2]
    num = (a * Vm).reshape(*lead, nr, m, nz, m).sum((-3, -1))
    den = Vm.reshape(nr, m, nz, m).sum((1, 3))
    return num / den


@dataclass(frozen=True)
class CoupledSetup:
    """Step 1, :func:`prepare`: the model domain on the DEM grid and the DEM's observables.

    ``re``, ``ze`` the DEM bin edges (``ze`` from the base top, ``z = 0``), ``V`` their
    volumes; ``rem``, ``zem``, ``Vm`` the model grid (``refine`` cells per bin and
    direction); ``c0m`` the model's initial state (the DEM's first window); ``t_out`` the
    sample times from the first window; ``dr``, ``dz`` the DEM centroid displacements,
    ``noise_r`` its radial noise; ``v_dem`` the DEM's time-mean ``v_theta`` over the steady
    windows, ``dist`` the bins' wall distances; ``cell`` the arguments of ``solve``
    (:func:`continuum.coupled.coupled_annular` or ``coupled_split_bottom``).
    """

    geometry: str
    t_out: FloatArray
    re: FloatArray
    ze: FloatArray
    z0: float
    V: FloatArray
    rem: FloatArray
    zem: FloatArray
    Vm: FloatArray
    refine: int
    c_dem: FloatArray
    c0m: FloatArray
    om_mean: FloatArray
    v_dem: FloatArray
    dist: FloatArray
    faces: dict[str, float]
    wall_speed: float
    d_mean: float
    dr: FloatArray
    dz: FloatArray
    noise_r: float
    cell: dict[str, Any]
    solve: Any = field(repr=False)

    @property
    def rc(self) -> FloatArray:
        return 0.5 * (self.re[1:] + self.re[:-1])

    @property
    def zc(self) -> FloatArray:
        return 0.5 * (self.ze[1:] + self.ze[:-1])


def _check_fields(fields: Mapping[str, Any]) -> tuple[FloatArray, ...]:
    """The DEM arrays ``t``, ``r_edges``, ``z_edges``, ``c_large``, ``omega``, checked."""
    for name in ("t", "r_edges", "z_edges", "c_large", "omega"):
        if name not in fields:
            raise ParameterError("fields", sorted(fields), f"must contain {name!r}")
    t = np.asarray(fields["t"], float)
    re, ze = np.asarray(fields["r_edges"], float), np.asarray(fields["z_edges"], float)
    _uniform("r_edges", re)
    _uniform("z_edges", ze)
    c_dem, om_dem = np.asarray(fields["c_large"], float), np.asarray(fields["omega"], float)
    shape = (t.size, re.size - 1, ze.size - 1)
    if t.ndim != 1 or t.size < 2 or np.any(np.diff(t) <= 0) or not np.all(np.isfinite(t)):
        raise ParameterError("t", t, "at least two increasing finite window times")
    for name, a in (("c_large", c_dem), ("omega", om_dem)):
        if a.shape != shape:
            raise ParameterError(name, a.shape, f"shape (n_t, n_r, n_z) = {shape}")
    return t, re, ze, c_dem, om_dem


def _refinement(refine: int | None, re: FloatArray, ze: FloatArray, params: NGFParams,
                d_min: float) -> int:
    """Model cells per DEM bin: given, or the least that resolves the cooperativity length."""
    h_bin = max(float(re[1] - re[0]), float(ze[1] - ze[0]))
    need = 1 if params.A <= 0 else int(np.ceil(h_bin / (2.0 * params.A * d_min) * (1 + 1e-9)))
    refine = need if refine is None else refine
    if not (isinstance(refine, int) and 1 <= refine <= 16):
        raise ParameterError("refine", refine, "an integer in [1, 16] (or None: the least that "
                             f"resolves the cooperativity length, here {need})")
    return refine


def prepare(fields: Mapping[str, Any], *, geometry: str, Omega: float, d_large: float,
            d_small: float, params: NGFParams, bottom: str = "fixed", R_s: float | None = None,
            wall_faces: Sequence[float] | None = None, refine: int | None = None,
            steady_from: int = 1, noise_r: float | None = None) -> CoupledSetup:
    """Step 1: check the DEM fields and set the model up on their grid (module docstring 1)."""
    if geometry not in GEOMETRIES:
        raise ParameterError("geometry", geometry, f"one of {GEOMETRIES}")
    t, re, ze, c_dem, om_dem = _check_fields(fields)
    m = _refinement(refine, re, ze, params, min(d_large, d_small))
    if not 0 <= steady_from < t.size:
        raise ParameterError("steady_from", steady_from, f"a window index in [0, {t.size})")
    if geometry == "split_bottom":
        if abs(re[0]) > 1e-9 * re[-1]:
            raise ParameterError("r_edges", re[0], "a split-bottom grid starts at the axis r = 0")
        if R_s is None or not 0 < R_s < re[-1]:
            raise ParameterError("R_s", R_s, f"the split radius in (0, {re[-1]:.4g})")
    nr, nz = re.size - 1, ze.size - 1
    H, ze0 = float(ze[-1] - ze[0]), ze - ze[0]
    V = _volumes(re, ze0)
    rem, zem = np.linspace(re[0], re[-1], m * nr + 1), np.linspace(0.0, H, m * nz + 1)
    c0 = np.clip(_fill(c_dem[0], V), 0.0, 1.0)
    om_mean = np.nanmean(om_dem[steady_from:], axis=0)
    faces = {"inner": float(re[0]), "outer": float(re[-1])}
    if wall_faces is not None:
        faces = {"inner": float(wall_faces[0]), "outer": float(wall_faces[1])}
    if geometry == "annular":
        cell: dict[str, Any] = {"R_i": float(re[0]), "R_o": float(re[-1]), "H": H,
                                "Omega": Omega, "bottom": bottom}
    else:
        cell = {"R": float(re[-1]), "R_s": float(R_s), "H": H, "Omega": Omega}  # type: ignore[arg-type]
    dr, dz = (a - a[0] for a in centroid(c_dem, re, ze0))
    if noise_r is None:  # second differences: blind to a linear drift
        noise_r = float(np.std(np.diff(dr, 2)) / np.sqrt(6.0)) if t.size > 3 else float("nan")
    elif not (np.isfinite(noise_r) and noise_r >= 0):
        raise ParameterError("noise_r", noise_r, "a finite centroid noise >= 0 (or None)")
    rc, zc = 0.5 * (re[1:] + re[:-1]), 0.5 * (ze0[1:] + ze0[:-1])
    walls = ("inner", "outer", "bottom") if geometry == "annular" else ("outer", "bottom")
    return CoupledSetup(
        geometry=geometry, t_out=t - t[0], re=re, ze=ze0, z0=float(ze[0]), V=V, rem=rem,
        zem=zem, Vm=_volumes(rem, zem), refine=m, c_dem=c_dem,
        c0m=np.kron(c0, np.ones((m, m))), om_mean=om_mean, v_dem=rc[:, None] * om_mean,
        dist=wall_distance_annular(rc[:, None], zc[None, :], R_i=faces["inner"],
                                   R_o=faces["outer"], walls=walls),
        faces=faces,
        wall_speed=Omega * (faces["inner"] if geometry == "annular" else faces["outer"]),
        d_mean=float(np.mean(c0) * d_large + (1 - np.mean(c0)) * d_small), dr=dr, dz=dz,
        noise_r=float(noise_r), cell=cell,
        solve=coupled_annular if geometry == "annular" else coupled_split_bottom)


def fit_slip(setup: CoupledSetup, slip: str | float | Mapping[str, float], Omega: float
             ) -> tuple[dict[str, float], dict[str, str]]:
    """Step 2: the walls' slip lengths, calibrated from the DEM's first radial layer (module
    docstring 2) or given (one value or ``{"inner", "outer", "bottom"}``), with notes."""
    notes: dict[str, str] = {}
    if slip == "calibrate":
        slip_length = _calibrate_slip(setup.geometry, setup.rc, setup.om_mean, setup.faces,
                                      Omega, setup.d_mean, notes)
    elif isinstance(slip, Mapping):
        slip_length = {k: float(slip.get(k, 0.0)) for k in ("inner", "outer", "bottom")}
        notes = dict.fromkeys(slip_length, "given")
    else:
        slip_length = {k: float(slip) for k in ("inner", "outer", "bottom")}  # type: ignore[arg-type]
        notes = dict.fromkeys(slip_length, "given")
    for k, v in slip_length.items():
        if not (np.isfinite(v) and v >= 0):
            raise ParameterError(f"slip[{k!r}]", v, "a finite slip length >= 0")
    return slip_length, notes


def _calibrate_slip(geometry, r, omega_mean, R_face, Omega, d, notes):
    """Slip lengths at the side walls from the first radial layer (see the module docstring)."""
    slip = {"inner": 0.0, "outer": 0.0, "bottom": 0.0}
    v = r[:, None] * omega_mean
    sides = [("inner", 0, 1, R_face["inner"], Omega)] if geometry == "annular" else []
    sides.append(("outer", -1, -2, R_face["outer"], 0.0 if geometry == "annular" else Omega))
    for name, i0, i1, Rw, Om in sides:
        v1, v2 = v[i0], v[i1]
        gd = np.abs(r[i0] * (omega_mean[i1] - omega_mean[i0]) / (r[i1] - r[i0]))
        dv = np.abs(Rw * Om - v1)
        ok = np.isfinite(v1) & np.isfinite(v2) & (gd > 0)
        if not ok.any():
            notes[name] = "no slip: no finite first-layer samples"
            continue
        try:
            cal = calibrate_slip_length(dv[ok], 0.0 * dv[ok], shear_rate=gd[ok], d=d,
                                        y_first=abs(r[i0] - Rw))
            slip[name] = float(cal.slip_length)
            notes[name] = (f"Navier slip from {int(ok.sum())} first-layer samples: "
                           f"{cal.slip_length:.4g} +- {cal.stderr:.2g}")
        except ParameterError as err:
            notes[name] = f"no slip: {err}"
    notes["bottom"] = "no slip (rough base)"
    return slip


@dataclass(frozen=True)
class CoupledModel:
    """Step 3: the coupled model on a :class:`CoupledSetup`; :meth:`run` at one ``C_sr``."""

    setup: CoupledSetup
    slip_length: dict[str, float]
    params: NGFParams
    d_large: float
    d_small: float
    G: float = 1.0
    rho_s: float = 1.0
    phi: float = 0.6
    steps: int = 40
    flow_every: int = 2
    law: Mapping[str, float] | None = None

    def run(self, C: float) -> ModelRun:
        """The model at ``C_sr = C``, volume-averaged onto the DEM bins, with its errors."""
        s, m = self.setup, self.setup.refine
        flux = GeneralizedFlux(C_sr=float(C), d_large=self.d_large, d_small=self.d_small,
                               rho_s=self.rho_s, **dict(self.law or {}))
        t_end = float(s.t_out[-1])
        res = s.solve(s.c0m, flux=flux, t_end=t_end, t_out=s.t_out, dt=t_end / self.steps,
                      flow_every=self.flow_every, params=self.params, G=self.G,
                      rho_s=self.rho_s, phi=self.phi, slip_length=self.slip_length, **s.cell)
        cm = np.asarray(res.c)
        mass, mass0 = (cm * s.Vm).sum((1, 2)), float((s.c0m * s.Vm).sum())
        c = _coarsen(cm, m, s.Vm)
        v = _coarsen(np.asarray(res.extra["velocity"][0]), m, s.Vm)
        rbar, zbar = centroid(c, s.re, s.ze)
        dr, dz = rbar - rbar[0], zbar - zbar[0]
        later = slice(1, None)
        ok = np.isfinite(s.c_dem[later])
        errors = {
            "rms_c": float(np.sqrt(np.mean((c[later][ok] - s.c_dem[later][ok]) ** 2))),
            "rms_c_static": float(np.sqrt(np.mean((c[0][None] - s.c_dem[later])[ok] ** 2))),
            "centroid_r_err": float(np.max(np.abs(dr - s.dr))),
            "centroid_z_err": float(np.max(np.abs(dz - s.dz))),
        }
        return ModelRun(C_sr=float(C), c=c, v_theta=v, dr=dr, dz=dz, errors=errors,
                        mass_drift=float(np.max(np.abs(mass - mass0)) / mass0))


@dataclass
class CsrFit:
    """Step 4's result: the main run, the fit (NaN when unresolved) and why."""

    main: ModelRun
    C_sr: float
    C_sr_err: float
    resolved: bool
    reason: str
    response: float


def _unresolved_reason(setup: CoupledSetup, response: float, vals: Sequence[float]
                       ) -> str | None:
    """Why the DEM's radial drift cannot fix C_sr (module docstring 4), or None."""
    drift_err, dr_end = np.sqrt(2.0) * setup.noise_r, setup.dr[-1]
    if not np.isfinite(drift_err):
        return (f"{setup.t_out.size} windows: the centroid noise needs at least 4 (second "
                "differences); C_sr not resolved at this size")
    if abs(dr_end) <= 2 * drift_err:
        return (f"DEM radial drift {dr_end:.3g} within twice its uncertainty "
                f"{drift_err:.2g}: C_sr not resolved at this size")
    if response <= 2 * drift_err:
        return (f"model radial drift changes by {response:.3g} over C_sr in "
                f"[{vals[0]}, {vals[-1]}], within twice the DEM uncertainty "
                f"{drift_err:.2g}: C_sr not resolved at this size")
    return None


def _least_squares_C(model: CoupledModel, runs: dict[float, ModelRun], vals: Sequence[float],
                     max_fits: int) -> tuple[float, float, bool, float]:
    """``C_sr`` minimising the radial-drift misfit: bracket, expand, secant Gauss-Newton;
    returns ``(C_fit, C_err, at the bracket's top, the bracket's top)``."""
    dr_dem = model.setup.dr

    def chi2(C: float) -> float:
        C = float(C)
        if C not in runs:
            runs[C] = model.run(C)
        return float(np.sum((runs[C].dr[1:] - dr_dem[1:]) ** 2))

    grid = list(vals)
    for _ in range(4):  # expand upward while the largest value fits best
        if int(np.argmin([chi2(C) for C in grid])) < len(grid) - 1:
            break
        grid.append(2 * grid[-1])
    top = int(np.argmin([chi2(C) for C in grid])) == len(grid) - 1
    pts = sorted(grid, key=chi2)[:2]        # secant steps from the best two bracket values
    C_fit = pts[0]
    for _ in range(max_fits):
        Ca, Cb = pts[-2], pts[-1]
        J = (runs[Cb].dr[1:] - runs[Ca].dr[1:]) / (Cb - Ca)
        if not np.any(J):
            break
        best = min(pts, key=chi2)
        step = -float(np.sum((runs[best].dr[1:] - dr_dem[1:]) * J) / np.sum(J**2))
        C_new = float(np.clip(best + step, 0.0, 2 * grid[-1]))
        if C_new in runs or abs(C_new - best) <= 1e-4 * max(grid[-1], 1e-6):
            C_fit = min([*pts, C_new], key=chi2)
            break
        chi2(C_new)
        pts.append(C_new)
        C_fit = min(pts, key=chi2)
    Ca, Cb = sorted(pts, key=lambda C: abs(C - C_fit))[:2]
    slope = (runs[Cb].dr[1:] - runs[Ca].dr[1:]) / (Cb - Ca) if Cb != Ca else 0 * dr_dem[1:]
    n_fit = model.setup.t_out.size - 1
    sigma_fit = np.sqrt(chi2(C_fit) / (n_fit - 1)) if n_fit > 1 else 0.0
    sigma = max(model.setup.noise_r, float(sigma_fit))
    C_err = float(sigma / np.sqrt(np.sum(slope**2))) if np.any(slope) else float("inf")
    return C_fit, C_err, top, grid[-1]


def fit_C_sr(model: CoupledModel, runs: dict[float, ModelRun], vals: Sequence[float],
             C_sr: float | str = "calibrate", max_fits: int = 8) -> CsrFit:
    """Step 4: ``C_sr`` from the DEM's radial centroid drift, or the given value; the sweep
    ``runs`` (at ``vals``) are reused and extended (module docstring 4)."""
    response = abs(runs[vals[-1]].dr[-1] - runs[vals[0]].dr[-1])
    if C_sr != "calibrate":
        main = runs.get(float(C_sr)) or model.run(float(C_sr))
        return CsrFit(main, float("nan"), float("nan"), False, "C_sr given", response)
    why = _unresolved_reason(model.setup, response, vals)
    if why is None:
        C_fit, C_err, top, C_top = _least_squares_C(model, runs, vals, max_fits)
        resolved = bool(C_fit > 2 * C_err)
        why = ("radial centroid drift (least squares over the sample times)" if resolved else
               f"fitted C_sr = {C_fit:.3g} +- {C_err:.2g} is within twice its error of 0: "
               "C_sr not resolved at this size")
        if top:
            why += f"; best value at the bracket's top {C_top}"
        if resolved:
            return CsrFit(runs[C_fit], C_fit, C_err, True, why, response)
    else:
        C_fit, C_err = float("nan"), float("nan")
    main = runs[vals[0]] if vals[0] == 0.0 else model.run(0.0)
    return CsrFit(main, C_fit, C_err, False, why, response)


def compare_runs(model: CoupledModel, fit: CsrFit, runs: dict[float, ModelRun],
                 vals: Sequence[float], notes: dict[str, str]) -> CoupledComparison:
    """Step 5: the main run's velocity against the DEM's and the comparison record."""
    s = model.setup
    vel = velocity_comparison(s.v_dem, fit.main.v_theta, s.dist, d=s.d_mean,
                              v_scale=abs(s.wall_speed), mask=np.isfinite(s.v_dem))
    nr, nz = s.V.shape
    return CoupledComparison(
        geometry=s.geometry, t=s.t_out, r=s.rc, z=s.zc + s.z0, fit=fit,
        sensitivity=tuple(runs[C] for C in vals), slip_length=model.slip_length,
        slip_notes=notes, velocity=vel,
        dem={"c": s.c_dem, "v_theta": s.v_dem, "dr": s.dr, "dz": s.dz, "noise_r": s.noise_r,
             "drift_err": float(np.sqrt(2.0) * s.noise_r)},
        info={"refine": s.refine, "grid": (s.refine * nr, s.refine * nz),
              "wall_speed": float(s.wall_speed), "d_mean": s.d_mean, "runs": len(runs),
              "model_response_r": float(fit.response), "cell": dict(s.cell)},
    )


# deliberate: public keyword signature; G, rho_s, phi default as in the exact solutions
def coupled_comparison(
    fields: Mapping[str, Any],
    *,
    geometry: str = "annular",
    Omega: float,
    d_large: float,
    d_small: float,
    G: float = 1.0,
    rho_s: float = 1.0,
    phi: float = 0.6,
    params: NGFParams = DEFAULT_PARAMS,
    bottom: str = "fixed",
    R_s: float | None = None,
    wall_faces: Sequence[float] | None = None,
    C_sr: float | str = "calibrate",
    C_sr_values: Sequence[float] = (0.0, 0.05, 0.1, 0.2),
    slip: str | float | Mapping[str, float] = "calibrate",
    refine: int | None = None,
    steps: int = 40,
    flow_every: int = 2,
    steady_from: int = 1,
    max_fits: int = 8,
    noise_r: float | None = None,
    law: Mapping[str, float] | None = None,
) -> CoupledComparison:
    """Run the coupled axisymmetric model from the DEM's first window and compare (module
    docstring): :func:`prepare`, :func:`fit_slip`, the sweep of :meth:`CoupledModel.run`,
    :func:`fit_C_sr`, :func:`compare_runs`.

    ``fields``: ``t`` ``(n_t,)``, ``r_edges``, ``z_edges`` (uniform), ``c_large`` and ``omega``
    ``(n_t, n_r, n_z)``. ``geometry``: ``"annular"`` (inner cylinder turning at ``Omega``,
    ``bottom`` of :func:`continuum.ngf.annular`) or ``"split_bottom"`` (``R_s`` the split
    radius; ``r_edges[0]`` must be 0, the axis). ``wall_faces``: radii of the side walls' faces
    for the slip calibration (default: the first and last radial edges). ``C_sr``:
    ``"calibrate"`` or a value (then no fit, ``sensitivity`` still holds the sweep). ``slip``:
    ``"calibrate"``, one slip length or ``{"inner", "outer", "bottom"}``. ``refine``: model cells
    per DEM bin and direction (default: the least number for which the model cells resolve the
    cooperativity length, :meth:`~continuum.rheology.NGFParams.check_resolution`);
    ``steps``: implicit steps to the last sample time (the flow is
    re-solved every ``flow_every``); ``steady_from``: first window of the time-mean DEM
    velocity; ``max_fits``: most Gauss-Newton runs of the C_sr fit; ``law``: further
    :class:`~continuum.fluxes.GeneralizedFlux` coefficients.
    """
    for name, v in (("Omega", Omega), ("d_large", d_large), ("d_small", d_small), ("G", G),
                    ("rho_s", rho_s), ("phi", phi), ("steps", steps),
                    ("flow_every", flow_every)):
        check_positive(name, v)
    setup = prepare(fields, geometry=geometry, Omega=Omega, d_large=d_large, d_small=d_small,
                    params=params, bottom=bottom, R_s=R_s, wall_faces=wall_faces,
                    refine=refine, steady_from=steady_from, noise_r=noise_r)
    vals = sorted({float(v) for v in C_sr_values})
    if len(vals) < 2 or vals[0] < 0 or not np.all(np.isfinite(vals)):
        raise ParameterError("C_sr_values", C_sr_values, "at least two finite values >= 0")
    if not (C_sr == "calibrate" or (np.isscalar(C_sr) and np.isfinite(float(C_sr))
                                    and float(C_sr) >= 0)):
        raise ParameterError("C_sr", C_sr, "'calibrate' or a finite value >= 0")
    slip_length, notes = fit_slip(setup, slip, Omega)
    model = CoupledModel(setup, slip_length, params, d_large, d_small, G=G, rho_s=rho_s,
                         phi=phi, steps=steps, flow_every=flow_every, law=law)
    runs: dict[float, ModelRun] = {C: model.run(C) for C in vals}
    fit = fit_C_sr(model, runs, vals, C_sr, max_fits)
    return compare_runs(model, fit, runs, vals, notes)


def coupled_prediction(
    fields: Mapping[str, Any],
    dem: Any,
    params: Mapping[str, float],
    *,
    t_start: float | None = None,
    **options: Any,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """:func:`coupled_comparison` of an annular or split-bottom DEM case, as
    :class:`segflow.h5io.Dataset` values for the continuum file.

    ``fields``: the case's annular fields (:func:`postprocess.read_fields`); ``dem``: its case
    folder (:func:`postprocess.read_case`: ``kind``, ``case``, ``cell``, ``gravity``,
    ``geometry``; the wall faces are the cell's); ``params``: ``mu_s, mu_2, I_0, A`` of the NGF;
    ``t_start``: start of the steady window for the DEM's time-mean velocity (default: from the
    second window); further ``options`` go to :func:`coupled_comparison`. Returns ``(datasets,
    info)``: ``c`` ``(n_t, n_r, n_z)`` of the main run, ``omega`` and ``v_theta`` ``(n_r, n_z)``
    of its final flow, ``c_sweep`` ``(n_C, n_t, n_r, n_z)`` at ``C_sr_sweep``,
    ``centroid_dr``/``_dz`` (model) and ``centroid_dr_dem``/``_dz_dem`` ``(n_t,)``,
    ``wall_speed``; ``info["coupled"]`` is :meth:`CoupledComparison.summary`.
    """
    from segflow.h5io import Dataset

    geom, cell = dem.geometry, dem.cell
    kind = dem.kind
    if kind not in GEOMETRIES:
        raise ParameterError("dem.kind", kind, f"one of {GEOMETRIES}")
    grains = dem_case(dem).grains
    t = np.asarray(fields["t"], float)
    steady_from = 1 if t_start is None else int(np.searchsorted(t, t_start))
    steady_from = min(max(steady_from, 0), t.size - 1)
    ngf = NGFParams(mu_s=params["mu_s"], mu_2=params["mu_2"], I_0=params["I_0"], A=params["A"])
    kw: dict[str, Any] = {
        "geometry": kind, "Omega": float(geom.omega), "d_large": grains.d_large,
        "d_small": grains.d_small, "G": dem.gravity_magnitude, "rho_s": grains.density,
        "params": ngf, "phi": dem.case.cell.packing, "steady_from": steady_from,
        "wall_faces": cell.wall_faces(geom),
    }
    if kind == "annular":
        kw["bottom"] = "fixed" if dem.case.cell.bottom == "rough" else "stress_free"
    else:
        kw["R_s"] = float(geom.split_radius)
    kw.update(options)
    out = coupled_comparison(fields, **kw)
    rc = out.r
    C = np.array([s.C_sr for s in out.sensitivity])
    data = {
        "t": Dataset(out.t, "time", "time since the first DEM window", dims=("t",)),
        "r": Dataset(rc, "length", "radial bin centres", dims=("r",)),
        "z": Dataset(out.z, "length", "vertical bin centres", dims=("z",)),
        "c": Dataset(out.run.c, "1", f"large-grain concentration (n_t, n_r, n_z), coupled "
                     f"{kind} model at C_sr = {out.run.C_sr:.4g}", dims=("t", "r", "z")),
        "v_theta": Dataset(out.run.v_theta, "length/time",
                           "azimuthal velocity of the model's final flow", dims=("r", "z")),
        "omega": Dataset(out.run.v_theta / rc[:, None], "1/time",
                         "angular velocity of the model's final flow", dims=("r", "z")),
        "v_theta_dem": Dataset(out.dem["v_theta"], "length/time",
                               "DEM azimuthal velocity, mean over the steady windows",
                               dims=("r", "z")),
        "C_sr_sweep": Dataset(C, "1", "C_sr values of the sensitivity runs", dims=("C_sr",)),
        "c_sweep": Dataset(np.stack([s.c for s in out.sensitivity]), "1",
                           "concentration of the sensitivity runs", dims=("C_sr", "t", "r", "z")),
        "centroid_dr": Dataset(out.run.dr, "length", "model large-grain radial centroid "
                               "displacement", dims=("t",)),
        "centroid_dz": Dataset(out.run.dz, "length", "model large-grain vertical centroid "
                               "displacement", dims=("t",)),
        "centroid_dr_dem": Dataset(out.dem["dr"], "length", "DEM large-grain radial centroid "
                                   "displacement", dims=("t",)),
        "centroid_dz_dem": Dataset(out.dem["dz"], "length", "DEM large-grain vertical centroid "
                                   "displacement", dims=("t",)),
        "wall_speed": Dataset(out.info["wall_speed"], "length/time", "turning wall's face speed"),
    }
    info = {"model": f"coupled_{kind}", "coupled": out.summary(),
            "grid": list(out.info["grid"]), "runs": out.info["runs"],
            "steady_from": steady_from}
    return data, info
