"""Validation records: the per-run measurements the claim builders read, built from a run's
measurements (``results/measurements``), coarse-grained fields and case, and the steadiness
test that decides from which window a run is steady.

A record is a plain mapping (arrays, numbers, a :class:`~postprocess.validation.core.RunInfo`
under ``info``); :func:`record_to_json` / :func:`record_from_json` carry it to and from the
small JSON files of the committed validation artefact.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict
from typing import Any

import numpy as np

from postprocess.measure import contact_class_stress, contact_counts
from postprocess.reader import iter_frames, read_case
from postprocess.shear_band import (
    band_segregation,
    fit_band,
    mean_over_windows,
    surface_band,
    surface_profile,
)
from postprocess.steady import steady_window
from postprocess.validation.core import RunInfo
from postprocess.validation.fenistein_van_hecke_2003 import MIN_CHANGE
from segflow.case import Case, CaseError, case_to_dict, derive, load_and_derive, load_case
from segflow.cells import for_case
from segflow.cells.shear_cell import critical_fraction, scaled_buoyancy
from segflow.cost import estimate


def run_info(case_id: str, case: Case | Mapping[str, Any], n_grains: int, *,
             steady: bool | None = None, steady_note: str = "",
             meas: Mapping[str, Any] | None = None) -> RunInfo:
    """:class:`RunInfo` of a validated case (or its mapping) in the cell's time unit
    (:meth:`segflow.cells.CellType.scales`): shear cells in strains ``gdot T``,
    gravity-driven cells in ``T / sqrt(d_s / g)``. ``T`` is the production time the run
    really had: with ``meas`` from a run continued in chunks until steady (``run.steady``),
    ``meas["steady"]["run"]["duration_run"]``; otherwise the case's ``run.duration``."""
    case = typed_case(case)
    ran = ((meas or {}).get("steady") or {}).get("run") or {}
    T = float(ran.get("duration_run") or case.run.duration)
    scales = for_case(case).scales(case)
    return RunInfo(case_id, int(n_grains), T / scales.time, scales.time_unit, steady,
                   steady_note)


def typed_case(case: Case | Mapping[str, Any]) -> Case:
    """The validated case of a case mapping (the campaign's case table holds mappings)."""
    return case if isinstance(case, Case) else load_and_derive(case, warn=False)[0]


def series_steady(t: Sequence[float], y: Sequence[float], *, observable: str = ""
                  ) -> tuple[bool, str, int | None]:
    """``(steady, note, first_index)`` of a time series by the project's steady-state detector
    (:func:`postprocess.steady.steady_window`: MSER start, slope within its correlated noise);
    a series too short to test counts as not steady, and says so."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    ok = np.isfinite(t) & np.isfinite(y)
    if ok.sum() < 4:
        return False, f"only {int(ok.sum())} samples of {observable or 'the series'}", None
    st = steady_window(t[ok], y[ok], observable=observable)
    idx = int(np.flatnonzero(ok)[st.index_start])
    if st.steady:
        return True, f"{observable or 'series'} steady from t = {st.t_start:.3g}", idx
    parts = st.criterion.split("; ")
    if "too few" in parts[0]:
        return False, f"{observable or 'series'}: {parts[0].split(' (')[0]}", None
    return False, f"{observable or 'series'} {st.verdict} ({parts[-1]})", None


def measured_steady(meas: Mapping[str, Any], t: Sequence[float], *,
                    ignore: Iterable[str] = ()) -> tuple[bool, str, int | None] | None:
    """Steadiness recorded by the fields stage (``meas["steady"]``: one
    :class:`postprocess.steady.SteadyState` mapping per observable, plus the driver's ``run``
    record), as ``(steady, note, first window of t at or after the latest start)``; ``None``
    when nothing is recorded. Observables named in ``ignore`` are left out (alpha of a mixed
    start, where it is ill-defined)."""
    rec = meas.get("steady")
    if not isinstance(rec, Mapping) or not rec:
        return None
    states = {k: v for k, v in rec.items()
              if k not in set(ignore) and isinstance(v, Mapping) and "verdict" in v}
    if not states:
        return None
    def label(k: str, v: Mapping[str, Any]) -> str:  # the driver's record: what it tested
        obs = str(v.get("observable") or k)
        return f"run.steady {obs}" if k == "run" else obs

    bad = [f"{label(k, v)} {v['verdict']}" for k, v in states.items()
           if v["verdict"] != "steady"]
    if bad:
        return False, "; ".join(bad), None
    starts = [float(v["t_start"]) for v in states.values()
              if isinstance(v.get("t_start"), int | float) and math.isfinite(v["t_start"])]
    t0 = max(starts) if starts else -math.inf
    ta = np.asarray(t, float)
    idx = int(np.searchsorted(ta, t0)) if ta.size else 0
    return (True, f"steady from t = {t0:.4g} "
            f"({', '.join(sorted(label(k, v) for k, v in states.items()))})",
            min(idx, max(ta.size - 1, 0)))


def steadiness(meas: Mapping[str, Any], t_windows: Sequence[float], *,
               thermo: tuple[Sequence[float], Sequence[float]] | None = None,
               series: Sequence[float] | None = None, observable: str = "KE",
               ignore: Iterable[str] = ()) -> tuple[bool, str, int | None]:
    """Is a run steady, and from which field window: ``(steady, note, first_window)``.

    In order of preference: the fields stage's detector records (:func:`measured_steady`), the
    thermo table's kinetic energy ``thermo = (t, ke)`` over the production part (from the first
    window's time on; one row per thermo interval, finer than the windows), or ``series``
    sampled at the windows ``t_windows`` (:func:`series_steady`).
    """
    tw = np.asarray(t_windows, float)
    got = measured_steady(meas, tw, ignore=ignore)
    if got is not None:
        return got
    if thermo is not None:
        tt, yy = (np.asarray(a, float) for a in thermo)
        keep = tt >= (tw[0] if tw.size else -np.inf)
        steady, note, i = series_steady(tt[keep], yy[keep], observable=observable)
        if steady and i is not None:
            return True, note, int(min(np.searchsorted(tw, tt[keep][i]), max(tw.size - 1, 0)))
        return steady, note, None
    if series is None:
        return False, "no steadiness record", None
    return series_steady(tw, series, observable=observable)



def _species_index(fields: Mapping[str, Any], name: str) -> int:
    sp = [x.decode() if isinstance(x, bytes) else str(x)
          for x in fields.get("species", ["small", "large"])]
    return sp.index(name) if name in sp else (1 if name == "large" else 0)


def kinetic_energy_series(fields: Mapping[str, Any]) -> np.ndarray:
    """Kinetic energy of the mean flow per window, ``sum_bins rho |v|^2 / 2`` (``(T,)``), from
    coarse-grained ``density (T, ...)`` and ``velocity (T, ..., 3)``: the steadiness proxy."""
    rho = np.nan_to_num(np.asarray(fields["density"], float))
    v = np.nan_to_num(np.asarray(fields["velocity"], float))
    return 0.5 * np.sum(rho * np.sum(v**2, axis=-1), axis=tuple(range(1, rho.ndim)))


def shear_record(meas: Mapping[str, Any], fields: Mapping[str, Any],
                 case: Case | Mapping[str, Any], case_id: str, n_grains: int,
                 thermo: tuple[Sequence[float], Sequence[float]] | None = None
                 ) -> dict[str, Any]:
    """A :func:`shear_cell_claims` record from a shear cell's measurements (``drag``,
    ``diffusivity``), fields (``t``, ``pressure``: the steadiness test) and case."""
    dr, df = meas["drag"], meas["diffusivity"]
    gd, d = float(dr["gdot"]), float(dr["d_bar"])
    steady, note, _ = steadiness(meas, fields["t"], thermo=thermo,
                                 series=np.nanmean(fields["pressure"], axis=-1),
                                 observable="KE" if thermo is not None else "pressure")
    s = typed_case(case).grains.size_ratio
    phic = critical_fraction(s)
    b_tilde = scaled_buoyancy(dr["B"], dr["phi"], phic)
    scale_p = dr["rho_star"] * d**2 * gd**2
    scale_d = d**2 * gd
    return {"info": run_info(case_id, case, n_grains, steady=steady, steady_note=note,
                             meas=meas),
            "kappa": dr["kappa"], "kappa_err": dr["kappa_err"], "I": dr["I"],
            "I_err": dr["I_err"], "B": dr["B"],
            "B_tilde": math.nan if b_tilde is None else b_tilde, "phi_c": phic,
            "phi": dr["phi"], "phi_rising": dr["phi_rising"], "size_ratio": s,
            "w_p_scaled": dr["w_p_scaled"], "w_p_scaled_err": dr["w_p_scaled_err"],
            "p_scaled": dr["p"] / scale_p, "p_scaled_err": dr["p_err"] / scale_p,
            "Dz_scaled": df["D_z"] / scale_d, "Dz_scaled_err": df["D_z_err"] / scale_d,
            "Dy_scaled": df["D_y"] / scale_d, "Dy_scaled_err": df["D_y_err"] / scale_d}


def chute_record(meas: Mapping[str, Any], fields: Mapping[str, Any],
                 case: Case | Mapping[str, Any], case_id: str, n_grains: int, *, margin: int = 2,
                 thermo: tuple[Sequence[float], Sequence[float]] | None = None
                 ) -> dict[str, Any]:
    """A chute record (3D or 2D) for :func:`chute_claims`, :func:`chute2d_claims`,
    :func:`peclet_claim` and :func:`bagnold_claim`.

    Steady when the mean-flow kinetic energy is steady (:func:`series_steady`) and, from a
    layered start, alpha(t) too (``segregation.steady_index``). Profiles are averaged over the
    steady windows (the last half when none); ``zeta`` is the height above the base over the
    bed depth (the field's bin edges span the bed); ``margin`` bins at each end are left out
    of the q/p layers (the base and surface layers are no bulk).
    """
    case = typed_case(case)
    info0 = run_info(case_id, case, n_grains, meas=meas)
    tau = for_case(case).scales(case).time
    t = np.asarray(fields["t"], float)
    ke = kinetic_energy_series(fields)
    layered = case.cell.initial == "layered"
    ignore = () if layered else ("alpha",)
    got = measured_steady(meas, t, ignore=ignore)
    steady, note, idx = steadiness(meas, t, thermo=thermo, series=ke, ignore=ignore)
    seg = meas.get("segregation", {})
    if got is None and layered and seg and int(seg.get("steady_index", -1)) < 0:
        steady = False
        note = (note + "; " if note else "") + "α(t) not steady"
    first = idx if (steady and idx is not None) else t.size // 2
    edges = np.asarray(fields["edges"], float)
    zeta = (np.asarray(fields["z"], float) - edges[0]) / (edges[-1] - edges[0])
    c = np.asarray(fields["c_large"], float)[first:]
    nw = max(c.shape[0], 1)
    rec: dict[str, Any] = {
        "info": RunInfo(case_id, info0.grains, info0.duration, info0.unit, steady, note),
        "angle": case.cell.angle_deg,
        "friction": case.contact.friction,
        "initial": case.cell.initial,
        "large_fraction": case.grains.volume_fractions["large"],
        "zeta": zeta, "c": np.nanmean(c, axis=0),
        "c_err": np.nanstd(c, axis=0, ddof=1) / math.sqrt(nw) if nw > 1 else None,
        "v": np.nanmean(np.asarray(fields["velocity"], float)[first:, :, 0], axis=0),
        "t_ke": (t - t[0]) / tau, "ke": ke, "steady_index": idx,
        # the bed's size in small diameters, and the time scale in seconds (SI cases)
        "depth_d": case.cell.height_d,
        "width_d": getattr(case.cell, "width_d", None) or case.cell.length_d,
        "time_unit_s": float(tau) if case.units == "si" else None,
    }
    if seg:
        ts = np.asarray(seg["t"], float)
        rec["t"] = (ts - ts[0]) / tau
        rec["alpha"] = np.asarray(seg["alpha"], float)
    rec.update(bulk_flow(fields, case, first))
    if "intrinsic_q_over_p" in fields:
        qp = np.asarray(fields["intrinsic_q_over_p"], float)
        inner = slice(margin, -margin if margin else None)
        rec.update({"steady": first, "c_large": np.asarray(fields["c_large"])[:, inner],
                    "qp_large": qp[_species_index(fields, "large")][:, inner],
                    "qp_small": qp[_species_index(fields, "small")][:, inner]})
    return rec


def bulk_flow(fields: Mapping[str, Any], case: Case | Mapping[str, Any], first: int
              ) -> dict[str, float]:
    """The bulk flow of a chute over its steady windows (from ``first`` on), as the 2D chute
    study ("How large grains increase bulk friction", section 4) measures it "over the whole
    flow volume": ``V`` the mean downslope velocity, ``P`` the mean pressure and ``rho`` the
    mean density over the bed's bins (equal bins: volume averages), ``H`` the bed depth (the
    field's bin edges span the bed) and ``d_mean = Phi d_L + (1 - Phi) d_S``."""
    g = typed_case(case).grains
    frac, d_s, d_l = g.volume_fractions["large"], g.d_small, g.d_large
    edges = np.asarray(fields["edges"], float)
    vx = np.asarray(fields["velocity"], float)[first:, ..., 0]
    out = {"H": float(edges[-1] - edges[0]), "d_mean": frac * d_l + (1.0 - frac) * d_s}
    for key, name in (("V", None), ("P", "pressure"), ("rho", "density")):
        a = vx if name is None else np.asarray(fields[name], float)[first:] \
            if name in fields else None
        out[key] = float(np.nanmean(a)) if a is not None and np.isfinite(a).any() else math.nan
    return out


def _rotating_run(case_id: str, case: Case | Mapping[str, Any], n_grains: int,
                  fields: Mapping[str, Any], meas: Mapping[str, Any] | None,
                  thermo: Any) -> tuple[RunInfo, int]:
    """A rotating cell's (annular, split-bottom) run info with its steady verdict, and the
    first steady window (the middle window when not steady): the rows judge the change the
    flow made since that window."""
    t = np.asarray(fields["t"], float)
    steady, note, idx = steadiness(meas or {}, t, thermo=thermo,
                                   series=kinetic_energy_series(fields), ignore=("alpha",))
    info0 = run_info(case_id, case, n_grains, meas=meas)
    info = RunInfo(case_id, info0.grains, info0.duration, info0.unit, steady, note)
    return info, (idx if (steady and idx is not None) else t.size // 2)


def annular_records(fields: Mapping[str, Any], continuum_c: np.ndarray | None,
                    case: Mapping[str, Any], case_id: str, n_grains: int,
                    meas: Mapping[str, Any] | None = None,
                    thermo: tuple[Sequence[float], Sequence[float]] | None = None,
                    continuum_fitted: bool = True) -> list[dict[str, Any]]:
    """:func:`annular_claims` records (DEM, and the continuum when given) from annular fields
    ``c_large (T, nr, nz)``, ``phi``, ``r``, ``z``: c_large means of the upper half of the bed
    (bins with phi above half its maximum), inner / outer half of the gap, per window over the
    whole run, and ``first``, the first steady window (the last half when not steady). A
    continuum series sampled at other times than the windows keeps its first and last state
    (``first`` = 1). ``continuum_fitted``: the continuum's parameters were fitted on this run
    (its record says ``fitted``: a calibration fit, never agreement)."""
    r, z = np.asarray(fields["r"], float), np.asarray(fields["z"], float)
    phi = np.nan_to_num(np.asarray(fields["phi"], float))
    t = np.asarray(fields["t"], float)
    info, first = _rotating_run(case_id, case, n_grains, fields, meas, thermo)
    bed = phi[-1] > 0.5 * phi[-1].max()
    zs = z[np.any(bed, axis=0)]
    top = z >= 0.5 * (zs.min() + zs.max()) if zs.size else np.zeros(z.size, bool)
    inner = r < 0.5 * (r.min() + r.max())
    m_in = bed & inner[:, None] & top[None, :]
    m_out = bed & ~inner[:, None] & top[None, :]
    out = []
    for which, c in (("DEM", np.asarray(fields["c_large"], float)), ("continuum", continuum_c)):
        if c is None:
            continue
        c = np.asarray(c, float)
        same = c.shape[0] == t.size
        c = c if same else c[[0, -1]]
        ti = [float(np.nanmean(w[m_in])) if m_in.any() else math.nan for w in c]
        to = [float(np.nanmean(w[m_out])) if m_out.any() else math.nan for w in c]
        out.append({"info": info, "which": which, "top_inner": ti, "top_outer": to,
                    "first": int(first) if same else 1,
                    **({"fitted": bool(continuum_fitted)} if which == "continuum" else {})})
    return out


def contact_class_series(case_dir: Any, *, start_time: float | None = None
                         ) -> dict[str, np.ndarray]:
    """Box-wide q/p of the contact classes of :func:`postprocess.measure.contact_class_stress`
    for every frame from ``start_time`` on: ``{"t", "large", "small", "small_small"}``
    (arrays over frames), for the 2D chute study's comparison of the phases."""
    case = read_case(case_dir)
    out: dict[str, list[float]] = {"t": [], "large": [], "small": [], "small_small": []}
    for fr in iter_frames(case, contacts=True):
        if start_time is not None and fr.time < start_time:
            continue
        cls = contact_class_stress(fr, large=case.large, flow_axis=case.flow_axis,
                                   depth_axis=case.depth_axis)
        out["t"].append(fr.time)
        for k in ("large", "small", "small_small"):
            out[k].append(cls[k]["q_over_p"])
    return {k: np.asarray(v, float) for k, v in out.items()}


def tracked_contacts(case_dir: Any, *, n_track: int = 10) -> dict[str, np.ndarray]:
    """Mean contacts per frame of the ``n_track`` small grains that sank most and the
    ``n_track`` large grains that rose most over the run (the chute study's tracked
    trajectories): ``{"contacts_small_sinking": (K,), "contacts_large_rising": (K,)}``."""
    case = read_case(case_dir)
    ax = case.depth_axis
    first = last = None
    for fr in iter_frames(case, contacts=False):
        if first is None:
            first = (fr.ids.copy(), fr.xu[:, ax].copy(), fr.species.copy())
        last = fr.xu[:, ax].copy()
    if first is None or last is None:
        raise ValueError(f"tracked_contacts: {case_dir} has no frames")
    ids, z0, sp = first
    dz = last - z0
    small = np.flatnonzero(sp == case.small)
    large = np.flatnonzero(sp == case.large)
    sink = small[np.argsort(dz[small])[:n_track]]
    rise = large[np.argsort(-dz[large])[:n_track]]
    cc = contact_counts(case, ids[np.concatenate([sink, rise])])
    counts = np.asarray(cc["counts"], float).mean(axis=0)
    return {"contacts_small_sinking": counts[: sink.size],
            "contacts_large_rising": counts[sink.size:]}



# --------------------------------------------------------------------------- JSON
def _plain(x: Any) -> Any:
    if isinstance(x, RunInfo):
        return {"__runinfo__": asdict(x)}
    if isinstance(x, np.ndarray):
        return [_plain(v) for v in x.tolist()]
    if isinstance(x, Mapping):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_plain(v) for v in x]
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")
    return x


def record_to_json(rec: Mapping[str, Any]) -> dict[str, Any]:
    """A record as plain JSON data: arrays as lists, NaN and infinities as strings, the
    :class:`RunInfo` tagged so that :func:`record_from_json` gives it back."""
    return _plain(rec)


def _restore(x: Any) -> Any:
    if isinstance(x, Mapping):
        if "__runinfo__" in x:
            return RunInfo(**x["__runinfo__"])
        return {k: _restore(v) for k, v in x.items()}
    if isinstance(x, list):
        vals = [_restore(v) for v in x]
        numeric = all(isinstance(v, int | float | np.ndarray) and not isinstance(v, bool)
                      for v in vals)
        if vals and numeric:
            try:
                return np.asarray(vals, float)
            except ValueError:  # ragged: keep the list of arrays
                return vals
        return vals
    if isinstance(x, str) and x in ("nan", "inf", "-inf"):
        return float(x)
    return x


def record_from_json(doc: Mapping[str, Any]) -> dict[str, Any]:
    """The record :func:`record_to_json` wrote: lists of numbers back as float arrays."""
    return _restore(doc)


# --------------------------------------------------------------------------- split-bottom
def _resolving_size(case: Case | Mapping[str, Any], n_grains: int, err: float, change: float
                    ) -> dict[str, Any]:
    """The split-bottom case scaled (R, R_s, H by one factor, the same duration) until the
    band change's error falls to ``change / 2``, the error taken to shrink as one over the
    square root of the grains, and its cost (:func:`segflow.cost.estimate`); empty when the
    error is unknown or already small enough."""
    if not (math.isfinite(err) and err > 0.5 * change):
        return {}
    factor = (2.0 * err / change) ** 2  # grains needed over the run's
    scale = factor ** (1.0 / 3.0)
    case = typed_case(case)
    data = case_to_dict(case)
    for key in ("radius_d", "split_radius_d", "height_d"):
        data["cell"][key] = round(getattr(case.cell, key) * scale, 3)
    try:
        big = load_case(data)
    except CaseError as why:
        return {"scale": scale, "grains": int(n_grains * factor), "core_hours": None,
                "why": str(why)}
    cost = estimate(big, derive(big))
    return {"scale": scale, "grains": cost.grains, "core_hours": cost.core_hours,
            "line": cost.line()}


def split_bottom_record(fields: Mapping[str, Any], continuum_omega: np.ndarray | None,
                        case: Case | Mapping[str, Any], case_id: str, n_grains: int,
                        meas: Mapping[str, Any] | None = None,
                        thermo: tuple[Sequence[float], Sequence[float]] | None = None,
                        slip_from: Sequence[str] | None = None) -> dict[str, Any]:
    """A :func:`~postprocess.validation.fenistein_van_hecke_2003.split_bottom_claims` record
    from a split-bottom run's (r, z) fields (``t``, ``r``, ``z``, ``omega``, ``phi``,
    ``c_large`` ``(T, nr, nz)``), the continuum's steady ``omega`` ``(nr, nz)`` on the same
    grid (or None) and the case: the DEM's surface band over the steady windows (the last
    half when not steady), the model's from its flow, the band change and the size that would
    resolve it. Lengths are in the case's units; ``Omega`` from ``R Omega / sqrt(g d)`` (the
    derived geometry's). ``slip_from``: the runs the model's wall slip was fitted on (None:
    this run's own first layer)."""
    case = typed_case(case)
    g, geom = case.grains, derive(case).geometry
    d_s = g.d_small
    R, R_s, H, Omega = geom.radius, geom.split_radius, geom.height, geom.omega
    info, first = _rotating_run(case_id, case, n_grains, fields, meas, thermo)
    frac = g.volume_fractions["large"]
    d_mean = frac * d_s * g.size_ratio + (1.0 - frac) * d_s
    rec: dict[str, Any] = {"info": info, "R": R, "R_s": R_s, "H": H, "d_mean": d_mean,
                           "Omega": Omega, "first": int(first), "dem": None, "ngf": None,
                           "slip_from": None if slip_from is None else list(slip_from)}
    try:
        rec["dem"] = surface_band(fields, Omega, first=first).to_dict()
    except ValueError as why:
        rec["dem_why"] = str(why)
    if continuum_omega is not None:
        prof = surface_profile(np.asarray(continuum_omega, float),
                               np.asarray(fields["phi"], float)[-1]) / Omega
        try:
            f = fit_band(np.asarray(fields["r"], float), prof)
            rec["ngf"] = {"r_c": f.r_c, "r_c_err": f.r_c_err, "W": f.W, "W_err": f.W_err,
                          "profile": prof}
        except (ValueError, RuntimeError) as why:
            rec["ngf_why"] = str(why)
    diff, _ = band_segregation(fields, Omega, first=first)
    tail = diff[first:][np.isfinite(diff[first:])] if diff.size else diff
    change: dict[str, Any] = {"value": math.nan, "err": math.nan, "n": int(tail.size),
                              "series": diff}
    if tail.size and math.isfinite(diff[0]):
        m, e, how = mean_over_windows(tail)
        s = float(tail.std(ddof=1)) if tail.size > 1 else math.nan
        # the first window is one sample of the same noise as the later ones
        change |= {"value": m - float(diff[0]), "err": math.hypot(e, s), "error_from": how}
    rec["band_change"] = change
    rec["resolve"] = _resolving_size(case, n_grains, float(change["err"]), MIN_CHANGE)
    return rec
