"""Calibration of the continuum closures on DEM measurements, with honest uncertainties.

* :func:`combine_kappa` — Bancroft & Johnson's (2021) drag constant
  :math:`\\kappa = w_p\\dot\\gamma/(b_r I^{7/4})` (their eq. 3.9) of each shear run (measured on
  its steady window, block errors), combined across runs with the Birge ratio
  (:func:`postprocess.uncertainty.combine_runs`): the error is inflated by
  :math:`\\sqrt{\\chi^2/\\nu}` when the runs disagree beyond their own errors;
* :func:`fit_diffusivity_law` — :math:`D_z/(\\bar d^2\\dot\\gamma) = D_a I^{-1/4} + D_b I^2`
  (Bancroft & Johnson 2021, eq. 3.18), weighted least squares, covariance scaled by
  :math:`\\max(1, \\chi^2/\\nu)`; one inertial number fits the amplitude with the paper's shape;
* :math:`\\mu(I)` (GDR MiDi 2004) of the DEM's grains through one point per steady run
  (:func:`fit_mu_I_runs`): a shear cell's :math:`\\tau/p` at its :math:`I`
  (:func:`shear_mu_point`), a chute's :math:`\\tan\\theta` at its bulk :math:`I`
  (:func:`chute_mu_point`, the 2D chute study's estimator), only runs of one contact law
  (:func:`material_of`), with :func:`postprocess.measure.fit_mu_I`; when the three
  parameters are not constrained, :math:`\\mu_s` alone with :math:`\\mu_2`, :math:`I_0`
  fixed at the paper's and the point that would constrain them named (``lift``). 2D chutes
  (disks) get their own (``mu_s_2d`` ...), and each other contact law of the shear cells its
  own from those cells (``mu_I_materials``; :func:`material_parameters` gives a case its
  grains' fit: the rotating cells share the shear cells' grains). The fit through the
  steady bins of the calibration chutes stays in the record as a cross-check (``mu_I_bins``);
* :func:`fit_segregation_rate` — :math:`S_r` of :class:`~continuum.fluxes.ShearRateFlux` by
  least squares of the 1D model against a chute's concentration history; error from the
  curvature of the misfit with ``N_eff = N / tau`` independent residuals;
* :func:`calibrate` — all of it from the campaign's measurement records and field files,
  returning the calibration record (values, errors, units, the runs' steady windows and a
  list of the runs that were not steady).

All calibrated parameters are dimensionless (:data:`UNITS`).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from continuum.errors import ParameterError
from continuum.fluxes import ShearRateFlux
from continuum.rheology import NGFParams
from continuum.slip import dem_velocity_profile, ngf_flow_check
from postprocess.measure import fit_mu_I
from postprocess.uncertainty import (
    combine_runs,
    format_value,
    integrated_autocorr_time,
    mean_error,
)
from segflow.quantities import CALIBRATED

__all__ = [
    "GRAIN_KEYS",
    "UNITS",
    "amplitude_from_misfit",
    "bed_depth",
    "calibrate",
    "chute_mu_point",
    "combine_kappa",
    "fill_nan",
    "fit_diffusivity_law",
    "fit_mu_I_runs",
    "fit_nonlocal_amplitude",
    "fit_segregation_rate",
    "fit_segregation_runs",
    "flow_check",
    "flow_profile",
    "flow_profiles",
    "grain_identity",
    "material_key",
    "material_of",
    "material_parameters",
    "mixture_diameter",
    "radial_parameters",
    "read_profile_fields",
    "rotating_parameters",
    "shear_mu_point",
    "shear_run",
    "solve_1d",
    "steady_windows",
]

#: units of the calibrated parameters (all dimensionless) and what they mean
#: (segflow/quantities.yaml)
UNITS = CALIBRATED


# --------------------------------------------------------------------------- field helpers
def read_profile_fields(path: str | Path, names: Sequence[str] | None = None
                        ) -> dict[str, np.ndarray]:
    """The ``fields`` group of a segflow field file as ``{name: array}``
    (:func:`postprocess.read_fields`); a profile's depth coordinate is also given as ``z``
    (it is named ``y`` in 2D files)."""
    from postprocess import read_fields

    out = read_fields(path, names)
    if "depth" in out:
        out.setdefault("z", out["depth"])
    return out


def fill_nan(a: ArrayLike) -> np.ndarray:
    """Fill NaN entries of a 1D array by linear interpolation (constant beyond the ends)."""
    arr = np.array(a, dtype=float)
    ok = np.isfinite(arr)
    if not ok.any():
        raise ValueError("fill_nan: the profile has no finite values")
    idx = np.arange(arr.size)
    arr[~ok] = np.interp(idx[~ok], idx[ok], arr[ok])
    return arr


def steady_windows(t: ArrayLike, t_start: float | None, *, skip: int = 1) -> np.ndarray:
    """Boolean mask ``(n_windows,)`` of the field windows at or after ``t_start``.

    ``t_start=None`` (no steady-state information): every window after the first ``skip``.
    At least the last window is always kept, so a run that never became steady still gives
    its latest profile (the caller flags it).
    """
    ta = np.asarray(t, dtype=float).ravel()
    if ta.size == 0:
        raise ValueError("steady_windows: no windows")
    mask = (np.arange(ta.size) >= min(skip, ta.size - 1)) if t_start is None else (
        ta >= float(t_start))
    if not mask.any():
        mask[-1] = True
    return mask


def flow_profiles(fields: Mapping[str, np.ndarray], mask: np.ndarray | None = None
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Time-mean ``|gdot|``, ``I`` (>= 1e-3) and ``d_bar`` profiles over the windows in ``mask``
    (default: all after the first), each ``(n_z,)`` with NaNs filled."""
    if mask is None:
        mask = steady_windows(fields["t"], None)
    with warnings.catch_warnings():          # all-NaN bins (empty) are filled below
        warnings.simplefilter("ignore", RuntimeWarning)
        gd = fill_nan(np.nanmean(np.abs(fields["shear_rate"][mask]), axis=0))
        inertial = fill_nan(np.nanmean(fields["inertial_number"][mask], axis=0))
        dbar = fill_nan(np.nanmean(fields["mean_diameter"][mask], axis=0))
    return gd, np.clip(inertial, 1e-3, None), dbar


def solve_1d(z: np.ndarray, c0: np.ndarray, t_out: np.ndarray, flux: ShearRateFlux, *,
             steps: int = 200) -> np.ndarray:
    """Concentration ``(n_t, n_z)`` of the 1D model from ``c0`` at the times ``t_out``
    (implicit steps of ``t_out[-1] / steps``)."""
    t_out = np.asarray(t_out, dtype=float)
    from continuum.segregation import solve_segregation_1d  # SciPy's sparse: on first use

    res = solve_segregation_1d(z, np.clip(c0, 0.0, 1.0), flux=flux, t_end=float(t_out[-1]),
                               t_out=t_out, dt=float(t_out[-1]) / steps, units="d")
    return np.asarray(res.c)


# --------------------------------------------------------------------------- chute flow
def mixture_diameter(case: Any) -> float:
    """Volume-weighted mean diameter of the case's mixture, ``f_L d_L + f_S d_S`` (length)."""
    g = case.grains
    f_l = float(g.volume_fractions.get("large", 0.0))
    return f_l * float(g.d_large) + (1.0 - f_l) * float(g.d_small)


def flow_profile(fields: Mapping[str, np.ndarray], t_start: float | None, case: Any,
                 *, name: str) -> dict[str, Any]:
    """The steady flow of a calibration chute, as a later prediction reads it (JSON-ready).

    ``fields``: its profile fields (``t``, ``z``, ``edges``, ``shear_rate``,
    ``inertial_number``, ``mean_diameter``, ``phi``); ``t_start``: start of its steady window;
    ``case``: its validated case (:class:`segflow.case.Case`). Returns ``zeta`` (bin centres
    over the bed depth ``H = edges[-1] - edges[0]``), ``gamma_dot``, ``inertial``, ``d_bar``,
    ``phi_profile`` (each ``(n_z,)``), the mean solid fraction of the filled bins ``phi``,
    ``depth`` (``H``), ``height_d``, ``angle_deg``, ``dimension``, ``d_mix``
    (:func:`mixture_diameter`), ``windows`` and ``case`` (``name``).
    """
    mask = steady_windows(fields["t"], t_start)
    gd, inertial, dbar = flow_profiles(fields, mask)
    edges = np.asarray(fields["edges"], dtype=float)
    depth = float(edges[-1] - edges[0])
    phi = np.asarray(fields["phi"], dtype=float)[mask]
    filled = np.isfinite(phi) & (phi > 0.3 * np.nanmax(phi))
    with warnings.catch_warnings():          # all-NaN bins (empty) are filled below
        warnings.simplefilter("ignore", RuntimeWarning)
        phi_z = np.nan_to_num(np.nanmean(phi, axis=0), nan=0.0)
    return {"case": name, "zeta": ((np.asarray(fields["z"]) - edges[0]) / depth).tolist(),
            "phi_profile": phi_z.tolist(),
            "gamma_dot": gd.tolist(), "inertial": inertial.tolist(), "d_bar": dbar.tolist(),
            "phi": float(np.mean(phi[filled])), "depth": depth,
            "height_d": float(case.cell.height_d), "angle_deg": float(case.cell.angle_deg),
            "dimension": int(case.cell.dimension),
            "d_mix": mixture_diameter(case), "windows": int(mask.sum())}


def bed_depth(case: Any, phi: float) -> float:
    """Depth of the case's settled bed at the solid fraction ``phi``: the grains are counted
    for ``height_d d_small`` at ``cell.packing`` (:meth:`segflow.cells.chute.Chute.bulk`), so
    they fill ``height_d d_small packing / phi``."""
    return float(case.cell.height_d) * float(case.grains.d_small) * float(
        case.cell.packing) / float(phi)


# --------------------------------------------------------------------------- shear sweep
def shear_run(meas: Mapping[str, Any], name: str) -> dict[str, Any]:
    """One shear run's calibration row from its measurement record (``drag``, ``diffusivity``
    and optionally ``steady``): kappa, I, B, w_p and ``D_z / (d_bar^2 gdot)`` with errors,
    and the steady window (verdict, t_start, criterion)."""
    dr, df = meas["drag"], meas["diffusivity"]
    scale = dr["d_bar"] ** 2 * dr["gdot"]
    st = dr.get("steady_state") or {}
    return {"file": name, "I": dr["I"], "I_err": dr["I_err"], "B": dr["B"],
            "kappa": dr["kappa"], "kappa_err": dr["kappa_err"], "w_p": dr["w_p"],
            "w_p_err": dr["w_p_err"], "Dz_scaled": df["D_z"] / scale,
            "Dz_scaled_err": df["D_z_err"] / scale, "n_frames": dr.get("n_frames"),
            "n_blocks": dr.get("n_blocks"),
            "steady": {"verdict": st.get("verdict", "unknown"), "t_start": st.get("t_start"),
                       "observable": st.get("observable"),
                       "criterion": st.get("criterion", "no steady-state test recorded")}}


def combine_kappa(runs: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """kappa across shear runs: Birge-ratio combination of the per-run ``kappa ± kappa_err``.

    Runs whose error is not finite and positive are left out (listed in ``excluded``). The
    result holds ``value``, ``err`` (inflated), ``err_stat``, ``chi2``, ``dof``, ``birge``,
    ``p_value``, ``max_weight`` (the share of the heaviest run), ``scatter`` and the runs that
    were not steady (``not_steady``).
    """
    use = [r for r in runs if math.isfinite(r["kappa_err"]) and r["kappa_err"] > 0
           and math.isfinite(r["kappa"])]
    if not use:
        raise ValueError("combine_kappa: no shear run has a finite kappa with an error > 0 "
                         f"(runs: {[r.get('file') for r in runs]})")
    c = combine_runs([r["kappa"] for r in use], [r["kappa_err"] for r in use])
    return c.to_dict() | {
        "value": c.mean, "units": "1",
        "excluded": [r.get("file") for r in runs if r not in use],
        "not_steady": [r.get("file") for r in use
                       if r.get("steady", {}).get("verdict", "steady") != "steady"],
        "method": "inverse-variance mean of the runs' steady-window kappa (block errors), "
                  "error inflated by the Birge ratio sqrt(chi2/dof) when > 1"}


def paper_kappa_and_diffusivity(paper: Mapping[str, float]) -> tuple[dict[str, Any],
                                                                      dict[str, Any]]:
    """kappa and the D_z law from the literature values (config ``paper``), for a campaign
    without a shear-cell case: ``kappa_err`` from ``paper["kappa_err"]`` where given (the
    quoted 0.03 of Bancroft & Johnson 2021), the D_z coefficients without an error (nan)."""
    how = "paper value (no shear-cell case in the campaign)"
    kap = {"value": float(paper["kappa"]), "err": float(paper.get("kappa_err", math.nan)),
           "err_stat": math.nan, "chi2": math.nan, "dof": 0, "birge": math.nan,
           "p_value": math.nan, "max_weight": math.nan, "units": "1", "excluded": [],
           "not_steady": [], "method": how}
    dz = {"D_a": float(paper["D_a"]), "D_a_err": math.nan, "D_b": float(paper["D_b"]),
          "D_b_err": math.nan, "method": how}
    return kap, dz


def fit_diffusivity_law(I: ArrayLike, y: ArrayLike, yerr: ArrayLike, *,
                        paper: Mapping[str, float]) -> dict[str, Any]:
    """``y = D_a I^-1/4 + D_b I^2`` weighted by ``1/yerr^2``.

    With two or more runs spread over ``ptp(I) > 0.02``: linear least squares; the covariance
    is scaled by ``max(1, chi2/dof)`` (Birge) so scattered runs widen the errors. Otherwise
    the amplitude is fitted with the paper's ratio ``D_b/D_a`` (``paper["D_a"]``,
    ``paper["D_b"]``).
    """
    Ia, ya = np.asarray(I, float), np.asarray(y, float)
    ea = np.maximum(np.asarray(yerr, float), 1e-12)
    A = np.stack([Ia**-0.25, Ia**2], axis=1) / ea[:, None]
    if Ia.size >= 3 and np.ptp(Ia) > 0.02:
        coef, *_ = np.linalg.lstsq(A, ya / ea, rcond=None)
        cov = np.linalg.pinv(A.T @ A)
        chi2 = float(np.sum((A @ coef - ya / ea) ** 2))
        dof = Ia.size - 2
        scale = max(1.0, chi2 / dof)
        cov = cov * scale
        return {"D_a": float(coef[0]), "D_a_err": float(np.sqrt(cov[0, 0])),
                "D_b": float(coef[1]), "D_b_err": float(np.sqrt(cov[1, 1])),
                "chi2": chi2, "dof": dof, "birge": math.sqrt(chi2 / dof),
                "method": "weighted least squares of D_a I^-1/4 + D_b I^2, covariance x "
                          "max(1, chi2/dof)"}
    ratio = paper["D_b"] / paper["D_a"]
    shape = Ia**-0.25 + ratio * Ia**2
    w = 1.0 / ea**2
    a = float(np.sum(w * ya * shape) / np.sum(w * shape**2))
    err = float(np.sqrt(1.0 / np.sum(w * shape**2)))
    if Ia.size > 1:
        chi2 = float(np.sum(w * (ya - a * shape) ** 2))
        err *= max(1.0, math.sqrt(chi2 / (Ia.size - 1)))
    return {"D_a": a, "D_a_err": err, "D_b": a * ratio, "D_b_err": err * ratio,
            "method": "amplitude of D_a (I^-1/4 + (D_b/D_a) I^2) with the paper's ratio D_b/D_a "
                      "(too few inertial numbers for two parameters)"}


# --------------------------------------------------------------------------- mu(I) per run
def _series_mean(x: np.ndarray) -> tuple[float, float]:
    """Mean of a per-window series and its error: ``tau_int``-corrected with >= 4 windows
    (:func:`postprocess.uncertainty.mean_error`), ``std / sqrt(n)`` with 2-3, nan with one."""
    v = np.asarray(x, float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return math.nan, math.nan
    if v.size >= 4 and np.ptp(v) > 0:
        m, e, _ = mean_error(v)
        return float(m), float(e)
    if v.size >= 2:
        return float(v.mean()), float(v.std(ddof=1) / math.sqrt(v.size))
    return float(v[0]), math.nan


def material_of(contact: Any) -> tuple[str, float, float]:
    """The grains' contact law as ``(model, friction, restitution)`` of a case's ``contact``
    (a mapping or an object): runs with different ones are different materials, whose mu(I)
    is not one curve."""
    get = contact.get if isinstance(contact, Mapping) else (
        lambda k, default=None: getattr(contact, k, default))
    return (str(get("model", "")), round(float(get("friction", math.nan)), 6),
            round(float(get("restitution", math.nan)), 6))


def shear_mu_point(meas: Mapping[str, Any], fields: Mapping[str, np.ndarray],
                   t_start: float | None) -> dict[str, float]:
    """A steady shear cell's mu(I) point: ``I ± I_err`` of its drag record (block errors) and
    ``mu = tau/p`` the mean over its steady windows of the bin-mean stress ratio, error from
    the window series (:func:`_series_mean`)."""
    mask = steady_windows(fields["t"], t_start)
    with warnings.catch_warnings():          # all-NaN windows give NaN and are dropped
        warnings.simplefilter("ignore", RuntimeWarning)
        per_window = np.nanmean(np.asarray(fields["mu"], float)[mask].reshape(
            int(mask.sum()), -1), axis=1)
    mu, mu_err = _series_mean(per_window)
    dr = meas["drag"]
    return {"I": float(dr["I"]), "I_err": float(dr["I_err"]), "mu": mu, "mu_err": mu_err}


def chute_mu_point(fields: Mapping[str, np.ndarray], t_start: float | None, case: Any
                   ) -> dict[str, float]:
    """A steady chute's mu(I) point by the 2D chute study's per-run estimator (section 4):
    ``mu = tan(theta)`` (the momentum balance of a steady uniform flow: ``tau/p = tan theta``
    at every depth, so no error) at the bulk inertial number
    ``I = d_mean (5/3) V / (H sqrt(P/rho))`` (Bagnold profile; V, P, rho averaged over the
    bed, :func:`postprocess.validation.records.bulk_flow` and
    :func:`postprocess.validation.chute_2d_friction.run_point`), taken per steady window and
    averaged, its error from the window series."""
    # deferred: start-up time (the validation package loads the readers and every claim module)
    from postprocess.validation.chute_2d_friction import run_point
    from postprocess.validation.records import bulk_flow

    mask = np.flatnonzero(steady_windows(fields["t"], t_start))
    keys = ("velocity", "pressure", "density")
    values = []
    for w in mask:
        one = {"edges": fields["edges"], **{k: np.asarray(fields[k])[w:w + 1] for k in keys}}
        rec = bulk_flow(one, case, 0)
        values.append(run_point(rec | {"angle": float(case.cell.angle_deg)})[0])
    I, I_err = _series_mean(np.asarray(values))
    return {"I": I, "I_err": I_err, "mu": math.tan(math.radians(float(case.cell.angle_deg))),
            "mu_err": 0.0}


def fit_mu_I_runs(points: Mapping[str, Mapping[str, float]], *, paper: Mapping[str, float]
                  ) -> dict[str, Any]:
    """mu(I) through one point per steady run (:func:`shear_mu_point`, :func:`chute_mu_point`)
    with :func:`postprocess.measure.fit_mu_I` (``independent=True``: absolute errors on mu and
    I, covariance scaled by the Birge ratio). Points without a finite error are left out
    (``excluded``). Degenerate (too few points, a range of I that does not fix the curve):
    ``mu_s`` alone with the paper's ``mu_2``, ``I_0`` (one run: ``mu_s`` from its point), and
    ``lift`` says which added point would constrain all three."""
    use = {k: p for k, p in points.items()
           if all(math.isfinite(p[q]) for q in ("I", "mu", "I_err", "mu_err"))
           and (p["mu_err"] > 0 or p["I_err"] > 0)}
    if not use:
        raise ValueError(f"fit_mu_I_runs: no run with a finite mu(I) point and error "
                         f"(runs: {sorted(points)})")
    names = sorted(use)
    col = {q: np.array([use[k][q] for k in names]) for q in ("I", "I_err", "mu", "mu_err")}
    fit = fit_mu_I(col["I"], col["mu"], sigma=col["mu_err"], sigma_I=col["I_err"],
                   independent=True, fixed=paper)
    return fit | {"runs": {k: dict(use[k]) for k in names},
                  "excluded": sorted(set(points) - set(use))}


# --------------------------------------------------------------------------- S_r
def fit_segregation_rate(z: np.ndarray, c_dem: np.ndarray, t_out: np.ndarray, *,
                         gamma_dot: np.ndarray, inertial: np.ndarray, d_bar: np.ndarray,
                         D_a: float, D_b: float, steps: int = 200, fit_points: int = 13,
                         log10_range: tuple[float, float] = (-3.0, 1.0),
                         xatol: float = 1e-3) -> dict[str, Any]:
    """Least-squares ``S_r`` of the 1D :class:`ShearRateFlux` model against ``c_dem (n_t, n_z)``.

    A scan of ``fit_points`` values of ``log10 S_r`` over ``log10_range``, then a bounded
    minimisation around the best (to ``xatol`` in ``log10 S_r``). The error: with
    ``chi2 = N_eff mse / mse_min`` and ``Delta chi2 = 1``,
    ``sigma(log10 S_r) = sqrt(2 mse_min / (N_eff mse''))``, where
    ``N_eff = N / tau_int`` of the residuals at the optimum (time-major order: neighbouring
    bins and windows are correlated).
    """
    c0 = c_dem[0]

    def model(log_sr: float) -> np.ndarray:
        flux = ShearRateFlux(gamma_dot=gamma_dot, inertial=inertial, d_bar=d_bar,
                             S_r=10**log_sr, D_a=D_a, D_b=D_b)
        return solve_1d(z, c0, t_out, flux, steps=steps)

    def misfit(log_sr: float) -> float:
        return float(np.mean((model(log_sr) - c_dem) ** 2))

    grid = np.linspace(*log10_range, fit_points)
    vals = np.array([misfit(g) for g in grid])
    j = int(np.argmin(vals))
    lo, hi = grid[max(j - 1, 0)], grid[min(j + 1, grid.size - 1)]
    from scipy.optimize import minimize_scalar  # imported on first use (start-up cost)

    best = minimize_scalar(misfit, bounds=(lo, hi), method="bounded", options={"xatol": xatol})
    x0, f0 = float(best.x), float(best.fun)
    resid = (model(x0) - c_dem).ravel()
    n = resid.size
    tau = max(1.0, integrated_autocorr_time(resid)) if n >= 4 and np.ptp(resid) > 0 else 1.0
    n_eff = n / tau
    h = 0.05
    curv = (misfit(x0 + h) - 2 * f0 + misfit(x0 - h)) / h**2
    sig_log = math.sqrt(2 * f0 / (n_eff * curv)) if curv > 0 else math.inf
    S_r = 10**x0
    at_edge = j in (0, grid.size - 1)
    return {"S_r": S_r, "S_r_err": S_r * math.log(10) * sig_log, "rms": math.sqrt(f0),
            "n_points": n, "tau_residuals": tau, "n_eff": n_eff, "at_scan_edge": at_edge,
            "scan": {"log10_S_r": grid.tolist(), "mse": vals.tolist()},
            "method": "least squares of the 1D model against the DEM c(z, t); error from the "
                      f"misfit curvature with N_eff = N / tau = {n}/{tau:.3g}"}


# --------------------------------------------------------------------------- rotating cells
#: the grain numbers by which :func:`radial_parameters` tells two rotating runs' grains apart
GRAIN_KEYS = ("d_large", "d_small", "density")


def grain_identity(grains: Any) -> dict[str, float]:
    """A case's grains (``case.grains``) as :func:`radial_parameters` compares them."""
    return {k: float(getattr(grains, k)) for k in GRAIN_KEYS}


def rotating_parameters(record: Mapping[str, Any], selected: str, dem: Any
                        ) -> tuple[dict[str, Any], str]:
    """The parameter set a rotating cell's coupled model solves with, and where its ``S_r``
    came from: :func:`segregation_parameters` of the case folder ``dem``'s dimension, with its
    grains' own mu(I) where the calibration ``record`` has it (:func:`material_parameters`).
    ``selected``: the record's parameter set (``calibrated`` / ``paper``)."""
    par, source = segregation_parameters(record[selected], dem.dimension)
    return par | material_parameters(record, dem.case.contact), source


def radial_parameters(fits: Sequence[Mapping[str, Any]], *, geometry: str,
                      grains: Mapping[str, float]) -> dict[str, Any]:
    """``C_sr`` and the wall slip lengths of a rotating cell, from the fits on *other* runs.

    ``fits``: records of the coupled model fitted on other annular or split-bottom runs
    (``case``, ``geometry``, ``grains``, ``C_sr``, ``C_sr_err``, ``slip_length``,
    ``slip_notes``; :func:`continuum.coupled_dem.coupled_prediction` with ``C_sr`` and the
    slip calibrated). Only runs of the same ``grains`` (:func:`grain_identity`) enter: the
    strain-rate-gradient coefficient is a property of the grains in the model (Liu, Singh &
    Henann 2023 calibrate it once and predict other flows). ``C_sr`` is their inverse-variance
    mean with the Birge-ratio inflation of
    :func:`postprocess.uncertainty.combine_runs` (runs that disagree beyond their errors are
    quoted with their scatter); a fit within its error of 0 enters as the measurement it is.
    A side wall's slip length is the mean over the runs of the same ``geometry`` whose fit of
    that wall succeeded (the wall's roughness and motion are the cell's: a split-bottom's
    turning outer wall is not an annular cell's fixed one); a wall no such run fitted gets no
    slip, and ``slip_notes`` says so. Raises :class:`ParameterError` when no run qualifies.
    """
    def same(g: Mapping[str, float]) -> bool:
        return all(math.isclose(float(g.get(k, math.nan)), float(grains[k]), rel_tol=1e-9)
                   for k in GRAIN_KEYS)

    usable = [f for f in fits if same(f.get("grains") or {})
              and math.isfinite(float(f.get("C_sr", math.nan)))
              and math.isfinite(float(f.get("C_sr_err", math.nan)))
              and float(f["C_sr_err"]) > 0]
    if not any(f.get("geometry") == geometry for f in usable):
        raise ParameterError("fits", [f.get("case") for f in fits],
                             f"at least one other {geometry} run of the same grains with a "
                             "finite C_sr fit")
    comb = combine_runs([f["C_sr"] for f in usable], [f["C_sr_err"] for f in usable])
    slip, notes, slip_from = {"inner": 0.0, "outer": 0.0, "bottom": 0.0}, {}, set()
    for wall in ("inner", "outer"):
        vals = [(f["case"], float(f["slip_length"][wall])) for f in usable
                if f.get("geometry") == geometry
                and str((f.get("slip_notes") or {}).get(wall, "")).startswith("Navier slip")]
        if vals:
            slip[wall] = float(np.mean([v for _, v in vals]))
            slip_from.update(c for c, _ in vals)
            notes[wall] = (f"Navier slip {slip[wall]:.4g}: mean of "
                           f"{', '.join(c for c, _ in vals)}")
        else:
            notes[wall] = f"no slip: no other {geometry} run fitted this wall"
    notes["bottom"] = "no slip (rough base)"
    return {"C_sr": max(comb.mean, 0.0), "C_sr_err": comb.err,
            "C_sr_from": [f["case"] for f in usable], "slip_length": slip,
            "slip_notes": notes, "slip_from": sorted(slip_from),
            "method": (f"inverse-variance mean of {comb.n_runs} fits on other runs of these grains"
                       + (f", error x Birge ratio {comb.birge:.3g}" if comb.inflated else ""))}


# --------------------------------------------------------------------------- the whole thing
def _steady_of(meas: Mapping[str, Any], key: str = "ke") -> dict[str, Any]:
    st = (meas.get("steady") or {}).get(key) or {}
    return {"verdict": st.get("verdict", "unknown"), "t_start": st.get("t_start"),
            "observable": st.get("observable", key),
            "criterion": st.get("criterion", "no steady-state test recorded")}


def segregation_parameters(params: Mapping[str, float], dimension: int
                           ) -> tuple[dict[str, float], str]:
    """The parameter set a case of ``dimension`` solves with, and where its ``S_r`` came from.

    A 2D case takes the disks' mu(I) (``mu_s_2d``, ``mu_2_2d``, ``I_0_2d``) and base slip
    (``slip_d_2d``) where the calibration has them, and ``S_r_2d`` when the calibration has
    one (``calibration_chute_2d``); otherwise, and in 3D, ``S_r`` (``"S_r"`` or ``"S_r_2d"``
    is returned as the source).
    """
    out = dict(params)
    if int(dimension) == 2:
        for k in ("mu_s", "mu_2", "I_0", "A", "slip_d"):
            if math.isfinite(float(out.get(k + "_2d", math.nan))):
                out[k], out[k + "_err"] = float(out[k + "_2d"]), float(out[k + "_2d_err"])
    if int(dimension) == 2 and "S_r_2d" in out and math.isfinite(float(out["S_r_2d"])):
        out["S_r"] = float(out["S_r_2d"])
        out["S_r_err"] = float(out.get("S_r_2d_err", math.nan))
        return out, "S_r_2d"
    return out, "S_r"


def _ids(value: str | Sequence[str] | None) -> list[str]:
    if value is None:
        return []
    return [value] if isinstance(value, str) else list(value)


def fit_segregation_runs(runs: Sequence[str], chute_fields: Mapping[str, Mapping[str, np.ndarray]],
                         steady: Mapping[str, Mapping[str, Any]], *, D_a: float, D_b: float,
                         steps: int, fit_points: int, xatol: float) -> dict[str, Any]:
    """``S_r`` fitted on each chute of ``runs`` (:func:`fit_segregation_rate`, flow profiles of
    its steady windows) and, for several, their Birge-ratio combination
    (:func:`postprocess.uncertainty.combine_runs`). Each run's fit reads only its own fields,
    so the combination over a subset is the same whatever the left-out runs' data are.
    Returns the combined fit's keys (``S_r``, ``S_r_err``, ``rms``, ``method`` ...) with
    ``runs`` (per-run fits, no scans) and ``scan`` (the first run's)."""
    fits = {}
    for cid in runs:
        f = chute_fields[cid]
        mask = steady_windows(f["t"], steady.get(cid, {}).get("t_start"))
        gd, inertial, dbar = flow_profiles(f, mask)
        fits[cid] = fit_segregation_rate(
            f["z"], np.stack([fill_nan(c) for c in f["c_large"]]), f["t"] - f["t"][0],
            gamma_dot=gd, inertial=inertial, d_bar=dbar, D_a=D_a, D_b=D_b, steps=steps,
            fit_points=fit_points, xatol=xatol)
    first = fits[runs[0]]
    out = dict(first)
    out["runs"] = {c: {k: v for k, v in fit.items() if k != "scan"} for c, fit in fits.items()}
    if len(runs) > 1:
        ok = [c for c in runs if math.isfinite(fits[c]["S_r_err"]) and fits[c]["S_r_err"] > 0]
        if not ok:
            raise ValueError(f"no S_r fit of {list(runs)} has a finite error > 0")
        comb = combine_runs([fits[c]["S_r"] for c in ok], [fits[c]["S_r_err"] for c in ok])
        out |= {"S_r": comb.mean, "S_r_err": comb.err,
                "rms": float(np.sqrt(np.mean([fits[c]["rms"] ** 2 for c in ok]))),
                "birge": comb.birge,
                "method": f"inverse-variance mean of the S_r fits of {ok} (error x Birge ratio "
                          f"when > 1); each: {first['method']}"}
    return out


def _mu_I_per_run(runs_3d: Sequence[str], runs_2d: Sequence[str],
                  chute_fields: Mapping[str, Mapping[str, np.ndarray]],
                  chute_cases: Mapping[str, Any] | None,
                  shear_measurements: Mapping[str, Mapping[str, Any]],
                  shear_fields: Mapping[str, Mapping[str, np.ndarray]],
                  shear_contacts: Mapping[str, Any] | None,
                  steady: Mapping[str, Mapping[str, Any]], paper: Mapping[str, float]
                  ) -> tuple[dict[str, Any] | None, dict[str, Any] | None, str,
                             dict[str, dict[str, Any]]]:
    """The per-run mu(I) fits (:func:`fit_mu_I_runs`): 3D from the 3D calibration chutes and
    the shear cells of the same contact law (``shear_contacts``: each cell's ``contact``;
    ``None`` takes every cell), 2D from the 2D calibration chutes alone (disks are another
    material), and one fit per other contact law of the shear cells, from its cells alone
    (the rheology of the rotating cells' grains: :func:`material_parameters`). Returns
    ``(fit_3d, fit_2d, why, by_material)``, a fit ``None`` where it cannot be made, ``why``
    the reason for the 3D one and ``by_material`` keyed by :func:`material_key`."""
    if chute_cases is None:
        return None, None, "no chute cases given", {}

    def t0(name: str) -> float | None:
        return steady.get(name, {}).get("t_start")

    mats = {material_of(chute_cases[c].contact) for c in runs_3d}
    pts: dict[str, dict[str, float]] = {
        c: chute_mu_point(chute_fields[c], t0(c), chute_cases[c]) for c in runs_3d}
    other: dict[str, str] = {}
    other_pts: dict[tuple[str, float, float], dict[str, dict[str, float]]] = {}
    for name, fs in shear_fields.items():
        if name not in shear_measurements or "mu" not in fs:
            continue
        contact = None if shear_contacts is None else shear_contacts.get(name)
        if shear_contacts is not None and (contact is None or material_of(contact) not in mats):
            other[name] = (f"contact {material_of(contact) if contact else 'unknown'}, the "
                           f"chutes' {sorted(mats)}")
            if contact is not None:
                other_pts.setdefault(material_of(contact), {})[name] = shear_mu_point(
                    shear_measurements[name], fs, t0(name))
            continue
        pts[name] = shear_mu_point(shear_measurements[name], fs, t0(name))
    by_material = {}
    for mat, mpts in other_pts.items():
        try:
            by_material[material_key(mat)] = fit_mu_I_runs(mpts, paper=paper) | {
                "material": list(mat), "A": float(paper["A"]),
                "A_note": "the poster's: no chute of these grains to fit it on"}
        except ValueError:
            continue
    fit3 = fit2 = None
    why = ""
    try:
        fit3 = fit_mu_I_runs(pts, paper=paper) | {
            "other_material": other, "material": [list(m) for m in sorted(mats)]}
    except ValueError as err:
        why = str(err)
    if runs_2d:
        try:
            fit2 = fit_mu_I_runs({c: chute_mu_point(chute_fields[c], t0(c), chute_cases[c])
                                  for c in runs_2d}, paper=paper) | {
                "material": [list(m) for m in
                             sorted({material_of(chute_cases[c].contact) for c in runs_2d})]}
        except ValueError:
            fit2 = None
    return fit3, fit2, why, by_material


def material_key(material: Sequence[Any]) -> str:
    """A contact law ``(model, friction, restitution)`` (:func:`material_of`) as a record
    key: ``linear/0.5/0.8``."""
    model, friction, restitution = material
    return f"{model}/{float(friction):g}/{float(restitution):g}"


def material_parameters(record: Mapping[str, Any], contact: Any) -> dict[str, Any]:
    """The mu(I) of a case's grains where the calibration ``record`` fitted their contact law
    apart from the chutes' (``uncertainty.mu_I_materials``: the shear cells of that law, one
    point per steady run): ``mu_s``, ``mu_2``, ``I_0`` with their errors, ``mu_I_from`` and the
    nonlocal amplitude ``A`` those grains take (the poster's); ``{}`` when it has none (the
    case then solves with the chutes' mu(I))."""
    fits = (record.get("uncertainty") or {}).get("mu_I_materials") or {}
    fit = fits.get(material_key(material_of(contact)))
    if not fit:
        return {}
    out = {**{k + e: float(fit[k + e]) for k in ("mu_s", "mu_2", "I_0") for e in ("", "_err")},
           "mu_I_from": sorted(fit.get("runs", {}))}
    return out | ({"A": float(fit["A"])} if "A" in fit else {})


def flow_check(fields: Mapping[str, np.ndarray], t_start: float | None, case: Any,
               params: Mapping[str, float], *, slip_d: float | None = None
               ) -> dict[str, Any]:
    """The NGF inclined plane against a chute's steady DEM velocity on the same bed
    (:func:`continuum.slip.ngf_flow_check`): the bed a prediction solves
    (:func:`bed_depth` at the flow's solid fraction), the slope,
    the mixture diameter, the case's gravity and grain density, the flow's mean solid
    fraction; mu(I) and ``A`` of ``params``. ``slip_d``: the base slip length in mixture
    diameters (``None``: calibrated on this run). Returns the check's record with
    ``slip_d``; ``status`` ``"ok"`` or why the NGF did not solve."""
    from segflow.case import derive  # deferred: start-up time (the case model loads pydantic)

    d = mixture_diameter(case)
    dem = dem_velocity_profile(fields, t_start)
    phi = np.asarray(fields["phi"], float)[steady_windows(fields["t"], t_start)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        phi_bed = float(np.nanmean(phi[phi > 0.3 * np.nanmax(phi)]))
    try:
        out = ngf_flow_check(
            dem, depth=bed_depth(case, phi_bed), theta=math.radians(float(case.cell.angle_deg)),
            d=d, params=NGFParams(mu_s=params["mu_s"], mu_2=params["mu_2"], I_0=params["I_0"],
                                  A=params["A"]),
            G=derive(case).gravity, rho_s=float(case.grains.density), phi=phi_bed,
            slip_length=None if slip_d is None else float(slip_d) * d)
    except (ParameterError, ValueError, RuntimeError) as err:
        return {"status": f"failed: {err}", "slip_d": math.nan, "velocity_err": math.nan,
                "inside_band": math.nan}
    return out | {"status": "ok", "slip_d": out["slip_length"] / d, "d_mix": d}


#: the nonlocal amplitudes the fit scans (log-spaced; the poster's 0.43 inside)
A_GRID = np.geomspace(0.05, 3.0, 25)


def fit_nonlocal_amplitude(runs: Sequence[str],
                           chute_fields: Mapping[str, Mapping[str, np.ndarray]],
                           chute_cases: Mapping[str, Any], steady: Mapping[str, Mapping[str, Any]],
                           params: Mapping[str, float], *, grid: ArrayLike = A_GRID
                           ) -> dict[str, Any]:
    """The NGF nonlocal amplitude A from the calibration chutes' steady velocity profiles.

    For each A of ``grid`` the NGF inclined plane of each run (:func:`flow_check`, its base
    slip fitted at that A, μ(I) of ``params``) gives the rms velocity misfit over the surface
    speed; A minimises the mean square misfit over the runs (a parabola in log A through the
    grid's best three), and its error is the jackknife over the runs (each left out in turn;
    none with one run). A minimum at an end of the grid is no fit (``resolved`` False): the
    profiles do not fix A there (a local rheology fits them as well), and the record says
    which end. Returns ``A``, ``A_err``, ``resolved``, ``why``, ``grid``, ``misfit`` (the mean
    square per grid value) and ``runs``."""
    A = np.asarray(grid, float)
    names = list(runs)
    err = np.array([[flow_check(chute_fields[c], steady.get(c, {}).get("t_start"),
                                chute_cases[c], dict(params) | {"A": float(a)})["velocity_err"]
                     for a in A] for c in names])
    return amplitude_from_misfit(A, err) | {"runs": names}


def amplitude_from_misfit(A: ArrayLike, err: ArrayLike) -> dict[str, Any]:
    """The selection of :func:`fit_nonlocal_amplitude` from ``err`` ``(n_runs, n_A)``, each
    run's velocity misfit at each amplitude of the grid ``A``: the least mean square over the
    runs (parabola in log A through the best three), the jackknife error over the runs, and
    ``resolved`` False with ``why`` when the least is at an end of the grid."""
    A, err = np.asarray(A, float), np.atleast_2d(np.asarray(err, float))

    def best(rows: Sequence[int]) -> tuple[float, int, np.ndarray]:
        """(A of the least mean square over ``rows``, its grid index or -1, the mean square)"""
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            m = np.nanmean(err[list(rows)] ** 2, axis=0)
        if not np.isfinite(m).any():
            return math.nan, -1, m
        j = int(np.nanargmin(m))
        if j in (0, A.size - 1) or not np.isfinite(m[j - 1:j + 2]).all():
            return float(A[j]), j, m
        x, y = np.log(A[j - 1:j + 2]), m[j - 1:j + 2]
        c2, c1, _ = np.polyfit(x, y, 2)
        return float(np.exp(-c1 / (2 * c2))) if c2 > 0 else float(A[j]), j, m

    n = err.shape[0]
    a_best, j, misfit = best(range(n))
    out: dict[str, Any] = {"grid": A.tolist(), "misfit": misfit.tolist(),
                           "method": "A minimising the mean square NGF velocity misfit of the "
                                     "calibration chutes (base slip fitted at each A), parabola "
                                     "in log A; error: jackknife over the runs"}
    if j < 0 or j in (0, A.size - 1):
        end = "no run's NGF solved" if j < 0 else (
            f"the misfit is least at the scan's {'lower' if j == 0 else 'upper'} end "
            f"(A = {A[j]:.3g}): the profiles do not fix A")
        return out | {"A": math.nan, "A_err": math.nan, "resolved": False, "why": end}
    a_err = math.nan
    if n > 1:
        jack = np.array([best([i for i in range(n) if i != k])[0] for k in range(n)])
        a_err = float(math.sqrt((n - 1) / n * np.sum((jack - jack.mean()) ** 2)))
    return out | {"A": a_best, "A_err": a_err, "resolved": True, "why": ""}


def _flow_checks(runs: Sequence[str], chute_fields: Mapping[str, Mapping[str, np.ndarray]],
                 chute_cases: Mapping[str, Any], steady: Mapping[str, Mapping[str, Any]],
                 params: Mapping[str, float]) -> tuple[dict[str, Any], float, float]:
    """:func:`flow_check` on each calibration chute of ``runs`` with its own base slip, and
    the slip length in mixture diameters over them: mean and standard error (nan with one)."""
    checks = {c: flow_check(chute_fields[c], steady.get(c, {}).get("t_start"),
                            chute_cases[c], params) for c in runs}
    sl = np.array([v["slip_d"] for v in checks.values() if math.isfinite(v["slip_d"])])
    mean = float(sl.mean()) if sl.size else math.nan
    err = float(sl.std(ddof=1) / math.sqrt(sl.size)) if sl.size > 1 else math.nan
    return checks, mean, err


def calibrate(*, shear_measurements: Mapping[str, Mapping[str, Any]],
              shear_fields: Mapping[str, Mapping[str, np.ndarray]],
              chute_fields: Mapping[str, Mapping[str, np.ndarray]],
              chute_measurements: Mapping[str, Mapping[str, Any]],
              calibration_chute: str | Sequence[str], paper: Mapping[str, float],
              fit_points: int = 13, steps: int = 200, xatol: float = 1e-3,
              calibration_chute_2d: str | Sequence[str] | None = None,
              leave_out: str | None = None,
              chute_cases: Mapping[str, Any] | None = None,
              shear_contacts: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The campaign's calibration record from its measurement records and field arrays.

    kappa and the D_z law from the shear runs (their steady windows); mu(I) through one
    point per steady run (windows after the kinetic energy became steady,
    ``chute_measurements[...]["steady"]["ke"]``): the 3D calibration chutes and the shear
    cells whose contact law (``shear_contacts``, by cell) is the chutes' (:func:`_mu_I_per_run`;
    needs ``chute_cases``, else the bins fit below is the calibrated one); as a cross-check
    (``uncertainty["mu_I_bins"]``) the calibration chutes' interior bins plus each shear
    run's steady-window mean (each weighted like a chute's bins of one window);
    S_r from the calibration chutes' whole concentration histories with flow profiles of their
    steady windows (:func:`fit_segregation_runs`). With ``calibration_chute_2d`` (2D chutes of
    disks), ``S_r_2d`` is fitted the same way on those: disks pack, collide and segregate
    differently from spheres (the 3D chute's S_r overshot the 2D chutes' segregation in the
    default campaign), so 2D cases take their own segregation rate; kappa, the D_z law and
    mu(I) stay shared. ``calibration_chute`` and ``calibration_chute_2d`` each name one chute
    or a list (replicas of one set-up).

    ``leave_out``: a chute dropped from both lists and from every input before anything is
    fitted (leave-one-out: the parameters that predict it are fitted without it; its data,
    if given, are never read). With ``chute_cases`` (validated cases of the calibration
    chutes), ``flows`` holds each one's steady flow (:func:`flow_profile`)
    for the predictions. Returns ``calibrated`` (floats; fixed parameters with
    ``*_err = nan``), ``formatted`` (significant digits), ``units``, ``uncertainty`` (how each
    error came about), ``fitted_on`` (the case ids the parameters were fitted on), ``steady``
    (per run), ``not_steady`` (runs used although not steady), and the tables the plots need
    (``shear_runs``, ``mu_I_fit``, ``S_r_scan``).
    """
    runs_3d = [c for c in _ids(calibration_chute) if c != leave_out]
    runs_2d = [c for c in _ids(calibration_chute_2d) if c != leave_out]
    if not runs_3d:
        raise ValueError(f"leave_out={leave_out!r} leaves no calibration chute for S_r "
                         f"(calibration_chute = {calibration_chute!r})")
    for key, cid in [("calibration_chute", c) for c in runs_3d] + [
            ("calibration_chute_2d", c) for c in runs_2d]:
        if cid not in chute_fields:
            raise KeyError(f"{key}={cid!r} is not among the chute cases {sorted(chute_fields)}")
    chute_fields = {c: chute_fields[c] for c in runs_3d + runs_2d}
    chute_measurements = {c: m for c, m in chute_measurements.items() if c in chute_fields}
    rows = [shear_run(m, name) for name, m in shear_measurements.items()]
    if rows:
        kap = combine_kappa(rows)
        dz = fit_diffusivity_law([r["I"] for r in rows], [r["Dz_scaled"] for r in rows],
                                 [r["Dz_scaled_err"] for r in rows], paper=paper)
    else:  # a campaign without a shear cell: kappa and the D_z law are the paper's
        kap, dz = paper_kappa_and_diffusivity(paper)

    steady: dict[str, dict[str, Any]] = {r["file"]: r["steady"] for r in rows}
    for name, meas in chute_measurements.items():
        steady[name] = _steady_of(meas, "ke")

    # mu(I): steady windows of the 3D calibration chutes (interior bins) + shear steady states
    I_ch, mu_ch, windows = [], [], 0
    for cid in runs_3d:
        fc = chute_fields[cid]
        mask = steady_windows(fc["t"], steady.get(cid, {}).get("t_start"))
        I_ch.append(fc["inertial_number"][mask][:, 2:-2])
        mu_ch.append(fc["mu"][mask][:, 2:-2])
        windows += int(mask.sum())
    n_per = max(I_ch[0].shape[1], 1)
    I_ch, mu_ch = np.concatenate(I_ch), np.concatenate(mu_ch)
    order_ch = np.arange(I_ch.size)
    I_sh, mu_sh = [], []
    for name, fs in shear_fields.items():
        m = steady_windows(fs["t"], steady.get(name, {}).get("t_start"))
        I_sh.append(float(np.nanmean(fs["inertial_number"][m])))
        mu_sh.append(float(np.nanmean(fs["mu"][m])))
    Iv = np.concatenate([I_ch.ravel(), I_sh])
    muv = np.concatenate([mu_ch.ravel(), mu_sh])
    # each shear run weighs as much as a chute's bins of one window
    sig = np.concatenate([np.ones(I_ch.size), np.full(len(I_sh), 1.0 / math.sqrt(n_per))])
    order = np.concatenate([order_ch, I_ch.size + np.arange(len(I_sh))])
    mu_fit = fit_mu_I(Iv, muv, sigma=sig, order=order, fixed=paper)
    mu_fit["points"] = {"I": Iv.tolist(), "mu": muv.tolist()}
    mu_fit["shear_points"] = {"I": I_sh, "mu": mu_sh}
    mu_fit["chute_windows"] = windows
    mu_runs, mu_runs_2d, why_runs, mu_materials = _mu_I_per_run(
        runs_3d, runs_2d, chute_fields, chute_cases, shear_measurements, shear_fields,
        shear_contacts, steady, paper)
    mu_cal = mu_runs if mu_runs is not None else mu_fit

    # S_r: the whole concentration histories; flow profiles from the steady windows
    fit_kw = {"D_a": dz["D_a"], "D_b": dz["D_b"], "steps": steps, "fit_points": fit_points,
              "xatol": xatol}
    sr = fit_segregation_runs(runs_3d, chute_fields, steady, **fit_kw)
    sr2 = fit_segregation_runs(runs_2d, chute_fields, steady, **fit_kw) if runs_2d else None

    calibrated = {"kappa": kap["value"], "kappa_err": kap["err"], "D_a": dz["D_a"],
                  "D_a_err": dz["D_a_err"], "D_b": dz["D_b"], "D_b_err": dz["D_b_err"],
                  "S_r": sr["S_r"], "S_r_err": sr["S_r_err"], "S_r_rms": sr["rms"],
                  "mu_s": mu_cal["mu_s"], "mu_s_err": mu_cal["mu_s_err"],
                  "mu_2": mu_cal["mu_2"], "mu_2_err": mu_cal["mu_2_err"],
                  "I_0": mu_cal["I_0"], "I_0_err": mu_cal["I_0_err"],
                  "A": float(paper["A"]), "A_err": float("nan")}
    if mu_runs_2d is not None:
        calibrated |= {f"{k}_2d{e}": mu_runs_2d[k + e] for k in ("mu_s", "mu_2", "I_0")
                       for e in ("", "_err")}
    checks: dict[str, Any] = {}
    a_fits: dict[str, dict[str, Any]] = {}
    if chute_cases is not None:     # the NGF flow on the calibration chutes, base slip fitted
        for runs, suffix in ((runs_3d, ""), (runs_2d, "_2d")):
            if not runs:
                continue
            par = {k: calibrated.get(k + suffix, calibrated[k]) for k in ("mu_s", "mu_2",
                                                                         "I_0", "A")}
            a_fit = fit_nonlocal_amplitude(runs, chute_fields, chute_cases, steady, par)
            a_fits["2d" if suffix else "3d"] = a_fit
            if a_fit["resolved"]:
                par["A"] = a_fit["A"]
                calibrated |= {f"A{suffix}": a_fit["A"], f"A{suffix}_err": a_fit["A_err"]}
            chk, sl, sl_err = _flow_checks(runs, chute_fields, chute_cases, steady, par)
            checks |= chk
            calibrated |= {f"slip_d{suffix}": sl, f"slip_d{suffix}_err": sl_err}
    if sr2 is not None:
        calibrated |= {"S_r_2d": sr2["S_r"], "S_r_2d_err": sr2["S_r_err"],
                       "S_r_2d_rms": sr2["rms"]}
    calibrated = {k: float(v) for k, v in calibrated.items()}
    formatted = {k: format_value(calibrated[k], calibrated.get(k + "_err"))
                 for k in UNITS if k in calibrated}
    for k in ("slip_d", "slip_d_2d"):     # fitted on one run: no spread to give an error
        if k in calibrated and math.isfinite(calibrated[k]) and not math.isfinite(
                calibrated[k + "_err"]):
            formatted[k] = f"{calibrated[k]:.3g} (one run: no error)"
    used = set(steady) & ({r["file"] for r in rows} | set(runs_3d) | set(runs_2d)
                          | set(shear_fields))
    flows = {}
    if chute_cases is not None:
        flows = {c: flow_profile(chute_fields[c], steady.get(c, {}).get("t_start"),
                                 chute_cases[c], name=c) for c in runs_3d + runs_2d}
    not_steady = sorted(k for k in used if steady[k]["verdict"] != "steady")
    return {
        "calibrated": calibrated, "formatted": formatted,
        "units": {k: {"units": u, "meaning": d} for k, (u, d) in UNITS.items()
                  if k in calibrated},
        "uncertainty": {"kappa": kap, "D_z": dz,
                        "mu_I": {k: v for k, v in mu_cal.items()
                                 if k not in ("points", "shear_points")},
                        "mu_I_bins": {k: v for k, v in mu_fit.items()
                                      if k not in ("points", "shear_points")},
                        **({"mu_I_2d": mu_runs_2d} if mu_runs_2d is not None else {}),
                        **({"mu_I_materials": mu_materials} if mu_materials else {}),
                        "S_r": {k: v for k, v in sr.items() if k != "scan"},
                        **({"S_r_2d": {k: v for k, v in sr2.items() if k != "scan"}}
                           if sr2 is not None else {}),
                        "A": a_fits or "not calibrated (paper value, fixed)"},
        "notes": {
            "kappa": (f"{kap['method']}; chi2/dof = {kap['chi2']:.3g}/{kap['dof']}, Birge "
                      f"ratio {kap['birge']:.3g}, heaviest run {kap['max_weight']:.0%} of the "
                      "weight") if rows else kap["method"],
            "D_z": dz["method"],
            "S_r": f"{sr['method']} ({runs_3d}, S = S_r d_bar |gdot|, flow profiles "
                   "of their steady windows)",
            **({"S_r_2d": f"{sr2['method']} ({runs_2d}, 2D disks; used by the "
                          "2D cases)"} if sr2 is not None else {}),
            "mu_I": (f"one point per steady run ({sorted(mu_runs['runs'])}): {mu_runs['method']}"
                     if mu_runs is not None else
                     f"{mu_fit['method']}; points: {runs_3d} (windows after their kinetic "
                     "energy became steady, interior bins) and the shear runs' steady windows"
                     f" (no per-run fit: {why_runs})"),
            "mu_I_bins": "cross-check: the calibration chutes' interior bins of their steady "
                         f"windows and the shear runs' means, {mu_fit['method']}",
            "A": "; ".join(
                f"{dim}: " + (f"{f['method']} ({len(f['runs'])} runs)" if f["resolved"] else
                              f"the poster's value: {f['why']}") for dim, f in a_fits.items())
            or "NGF nonlocal amplitude: not calibrated (paper value)",
            "slip_d": "NGF base slip length over the mixture diameter: v_b of the parabola "
                      "through each calibration chute's three lowest bins over the NGF's base "
                      "shear rate, mean over the chutes of a dimension (error: their spread)"},
        "fitted_on": sorted({*shear_measurements, *shear_fields, *runs_3d, *runs_2d}),
        "calibration_chutes": {"3d": runs_3d, "2d": runs_2d}, "left_out": leave_out,
        "flows": flows, "flow_checks": checks,
        "steady": steady, "not_steady": not_steady,
        "shear_runs": rows, "mu_I_fit": mu_fit, "S_r_scan": sr["scan"],
    }
