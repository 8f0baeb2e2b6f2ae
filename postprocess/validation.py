"""Validation against the source papers: one row per published claim, with a verdict.

Every row holds the published value (a value with its error, a range, or a bound), segflow's
value with its uncertainty, the size (grains) and duration (``t / sqrt(d/g)`` or shear strains)
of the runs behind it, and a verdict, decided by :func:`verdict`:

* ``agrees`` — a published value ``p +- e``: ``|v - p| <= 2 sqrt(s^2 + e^2)``; a published
  range ``[lo, hi]``: ``v`` lies within ``2 s`` of it; a bound (``v > b`` or ``v < b``): ``v``
  is beyond it by at least ``2 s``;
* ``disagrees`` — beyond those ``2 sigma`` on the wrong side;
* ``not resolved at this size`` — no finite measurement, a run behind it is not steady, the
  error bar is wider than the published band (``s > e``, or ``2 s > hi - lo``), or a bound is
  within ``2 s``; the row says which.

Claims (each builder returns :class:`Claim` rows from plain measurement records, so the rules
and the tests share them):

* Bancroft & Johnson 2021 (:func:`shear_cell_claims`): kappa = 0.17 +- 0.03 independent of the
  rising fraction; w_p linear in B-tilde; drag exponent 1.74 +- 0.11 over a decade of I below
  0.5; D_z/(d^2 gdot) ~ 0.05 with D_y below it; p ~ (Phi_c - Phi)^-2.
* "Discrete element modelling of grain size segregation in bi-disperse granular flows down
  chute" (:func:`chute_claims`): a layered bed inverts; alpha(t) rises faster on steeper slopes
  and ends higher for larger friction; sinking small grains have fewer contacts than rising
  large ones.
* "How large grains increase bulk friction in bi-disperse granular chute flows"
  (:func:`chute2d_claims`): q/p of contacts with large grains above that of small grains for a
  large fraction below 0.7; mu_s of the affine mu(I) fit rising with the large fraction.
* "A three-dimensional continuum model for coupled size segregation and flow in bidisperse
  granular mixtures" (:func:`continuum_claims`, :func:`annular_claims`, :func:`bagnold_claim`):
  the coupled continuum against the DEM concentration; Bagnold velocity profile; large grains at
  the top near the inner wall of the annular cell.
* Gray 2018 (:func:`peclet_claim`): the steady chute profile fitted by eq. 15 gives a Péclet
  number, beside the 11-19 of the chute experiments quoted there.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any, Literal

import numpy as np

from postprocess.measure import fit_mu_I_affine
from postprocess.uncertainty import combine_runs, curve_fit, format_value

__all__ = [
    "AGREES",
    "DISAGREES",
    "UNRESOLVED",
    "Claim",
    "Published",
    "RunInfo",
    "annular_claims",
    "annular_records",
    "bagnold_claim",
    "campaign_claims",
    "chute2d_claims",
    "chute_claims",
    "chute_record",
    "claims_table",
    "continuum_claims",
    "fit_bagnold_exponent",
    "fit_power_law",
    "fit_s_profile",
    "kinetic_energy_series",
    "peclet_claim",
    "phi_critical",
    "run_info",
    "series_steady",
    "shear_cell_claims",
    "shear_record",
    "tracked_contacts",
    "verdict",
    "write_claims",
]

AGREES = "agrees"
DISAGREES = "disagrees"
UNRESOLVED = "not resolved at this size"

BJ2021 = "Bancroft & Johnson 2021"
CHUTE3D = ("Discrete element modelling of grain size segregation in bi-disperse granular "
           "flows down chute")
CHUTE2D = "How large grains increase bulk friction in bi-disperse granular chute flows"
POSTER = ("A three-dimensional continuum model for coupled size segregation and flow in "
          "bidisperse granular mixtures")
GRAY2018 = "Gray 2018"
#: short citations (title key words) for table cells; the full titles are the sources
SHORT = {CHUTE3D: "“Grain size segregation … down chute” (LIGGGHTS DEM)",
         CHUTE2D: "“How large grains increase bulk friction” (2D chute)",
         POSTER: "“3D continuum model for coupled size segregation and flow” (poster)"}

#: Bancroft & Johnson 2021, table 2: critical packing fraction against size ratio (mu = 0.5).
PHI_C_TABLE = ((1.0, 0.587), (1.05, 0.588), (1.11, 0.589), (1.25, 0.591), (1.43, 0.596),
               (1.67, 0.603), (2.0, 0.612))


def phi_critical(size_ratio: float) -> float:
    """Phi_c(s) interpolated in Bancroft & Johnson 2021 table 2 (equal-volume mixtures)."""
    s, p = zip(*PHI_C_TABLE, strict=True)
    if not s[0] <= size_ratio <= s[-1]:
        raise ValueError(f"size_ratio={size_ratio}: Bancroft & Johnson 2021 table 2 covers "
                         f"{s[0]}..{s[-1]}")
    return float(np.interp(size_ratio, s, p))


# --------------------------------------------------------------------------- claims
@dataclass(frozen=True)
class Published:
    """A published claim: ``kind`` ``value`` (``value +- err``), ``range`` (``lo..hi``),
    ``above`` / ``below`` (a bound ``value``). ``text`` is how the row prints it."""

    kind: Literal["value", "range", "above", "below"]
    value: float = math.nan
    err: float = 0.0
    lo: float = math.nan
    hi: float = math.nan
    text: str = ""

    def __post_init__(self) -> None:
        if self.kind not in ("value", "range", "above", "below"):
            raise ValueError(f"Published.kind={self.kind!r}; allowed: value, range, above, below")
        if self.kind == "range" and not self.lo < self.hi:
            raise ValueError(f"Published range needs lo < hi, got {self.lo}..{self.hi}")
        if self.kind == "value" and not (math.isfinite(self.err) and self.err >= 0):
            raise ValueError(f"Published value needs a finite err >= 0, got {self.err}")


@dataclass(frozen=True)
class RunInfo:
    """Size and duration of one run: ``grains``, ``duration`` in ``unit`` (``t/sqrt(d/g)``
    or ``strains``), ``steady`` (``True``/``False``/``None`` = not assessed) and why."""

    case: str
    grains: int
    duration: float
    unit: str
    steady: bool | None = None
    steady_note: str = ""


def run_info(case_id: str, case: Mapping[str, Any], n_grains: int, *,
             steady: bool | None = None, steady_note: str = "",
             meas: Mapping[str, Any] | None = None) -> RunInfo:
    """:class:`RunInfo` of a validated case mapping: shear cells in strains ``gdot T``,
    gravity-driven cells in ``T / sqrt(d_s / g)``. ``T`` is the production time the run
    really had: with ``meas`` from a run continued in chunks until steady (``run.steady``),
    ``meas["steady"]["run"]["duration_run"]``; otherwise the case's ``run.duration``."""
    cell, run = case["cell"], case["run"]
    ran = ((meas or {}).get("steady") or {}).get("run") or {}
    T = float(ran.get("duration_run") or run["duration"])
    if cell["kind"] == "shear_cell":
        return RunInfo(case_id, int(n_grains), T * float(cell["shear_rate"]), "strains",
                       steady, steady_note)
    tau = math.sqrt(float(case["grains"]["d_small"]) / _gravity(case))
    return RunInfo(case_id, int(n_grains), T / tau, "t/sqrt(d/g)", steady, steady_note)


@dataclass
class Claim:
    """One validation row (see the module docstring for the verdict rules)."""

    id: str
    source: str
    claim: str
    quantity: str
    published: Published
    value: float
    err: float
    runs: list[RunInfo] = field(default_factory=list)
    verdict: str = UNRESOLVED
    reason: str = ""
    note: str = ""

    @property
    def grains(self) -> str:
        g = sorted({r.grains for r in self.runs})
        if not g:
            return "–"
        return str(g[0]) if len(g) == 1 else f"{g[0]}–{g[-1]}"

    @property
    def duration(self) -> str:
        if not self.runs:
            return "–"
        parts = []
        for unit in sorted({r.unit for r in self.runs}):
            d = sorted(r.duration for r in self.runs if r.unit == unit)
            lo, hi = f"{d[0]:.3g}", f"{d[-1]:.3g}"
            parts.append(f"{lo} {unit}" if lo == hi else f"{lo}–{hi} {unit}")
        return "; ".join(parts)

    @property
    def value_text(self) -> str:
        if not math.isfinite(self.value):
            return "–"
        return format_value(self.value, self.err if self.err > 0 else None, fixed="")

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["published"]["text"] = self.published.text
        d["grains"], d["duration"], d["value_text"] = self.grains, self.duration, self.value_text
        d["source_short"] = SHORT.get(self.source, self.source)
        return d


def verdict(published: Published, value: float, err: float, *, steady: bool | None = True,
            steady_note: str = "", n_sigma: float = 2.0) -> tuple[str, str]:
    """``(verdict, reason)`` of a measurement ``value +- err`` against ``published``.

    See the module docstring. ``steady=False`` (a run behind the value is not steady) gives
    ``not resolved`` whatever the numbers; ``None`` (not assessed) does not block a verdict.
    The reason is empty when the claim agrees.
    """
    if not (math.isfinite(value) and math.isfinite(err) and err >= 0):
        return UNRESOLVED, f"no finite measurement (value {value}, error {err})"
    if steady is False:
        return UNRESOLVED, "run not steady" + (f": {steady_note}" if steady_note else "")
    fmt = format_value(value, err if err > 0 else None, fixed="")
    if published.kind == "value":
        e = published.err
        if err > e > 0:
            return UNRESOLVED, (f"error bar ±{err:.2g} is wider than the published band ±{e:.2g}"
                                ": runs too small or too short")
        comb = math.hypot(err, e)
        dev = abs(value - published.value)
        if comb == 0:
            return (AGREES, "") if dev == 0 else (DISAGREES, f"{fmt} differs from "
                                                             f"{published.value:g}")
        z = dev / comb
        if z <= n_sigma:
            return AGREES, ""
        return DISAGREES, f"{fmt} is {z:.1f} sigma from {published.value:g} ± {e:g}"
    if published.kind == "range":
        lo, hi = published.lo, published.hi
        if 2 * err > hi - lo:
            return UNRESOLVED, (f"error bar ±{err:.2g} is wider than the published range "
                                f"{lo:g}–{hi:g}")
        dist = max(lo - value, value - hi, 0.0)
        if dist <= n_sigma * err:
            return AGREES, ""
        side = "below" if value < lo else "above"
        return DISAGREES, f"{fmt} lies {side} the published range {lo:g}–{hi:g}"
    sign = 1.0 if published.kind == "above" else -1.0
    margin = sign * (value - published.value)
    z = (math.inf if margin > 0 else -math.inf if margin < 0 else 0.0) if err == 0 else margin / err
    word = ">" if sign > 0 else "<"
    if z >= n_sigma:
        return AGREES, ""
    if z <= -n_sigma:
        return DISAGREES, f"{fmt}: the opposite of {word} {published.value:g}, beyond 2 sigma"
    return UNRESOLVED, (f"{fmt} is within {n_sigma:g} sigma of the bound {published.value:g}: "
                        "signal too weak at this size and duration")


def _claim(cid: str, source: str, text: str, quantity: str, published: Published, value: float,
           err: float, runs: Sequence[RunInfo], *, note: str = "", reason: str = "",
           force_unresolved: bool = False) -> Claim:
    """A row with its verdict; ``force_unresolved`` (with ``reason``) for claims the runs
    cannot test (one slope, an I range shorter than a decade...)."""
    steady = None
    notes = []
    for r in runs:
        if r.steady is False:
            steady = False
            notes.append(f"{r.case}" + (f" ({r.steady_note})" if r.steady_note else ""))
    if force_unresolved:
        v, why = UNRESOLVED, reason
    else:
        v, why = verdict(published, float(value), float(err), steady=steady,
                         steady_note=", ".join(notes))
        if reason and v != AGREES:
            why = f"{why}; {reason}" if why else reason
    return Claim(cid, source, text, quantity, published, float(value), float(err), list(runs),
                 v, why, note)


def _missing(cid: str, source: str, text: str, quantity: str, published: Published,
             what: str) -> Claim:
    return Claim(cid, source, text, quantity, published, math.nan, math.nan, [], UNRESOLVED,
                 f"no run of this kind in the campaign ({what})")


def _contrast(cid: str, source: str, text: str, quantity: str, published: Published,
              low: tuple[dict[str, Any], tuple[float, float]],
              high: tuple[dict[str, Any], tuple[float, float]], *, note: str) -> Claim:
    """A claim on the difference high − low of two runs' ``(value, error)`` measurements
    (errors added in quadrature)."""
    (lo, a), (hi, b) = low, high
    return _claim(cid, source, text, quantity, published, b[0] - a[0], math.hypot(a[1], b[1]),
                  [lo["info"], hi["info"]], note=note)


def _no_pair(cid: str, source: str, text: str, quantity: str, published: Published,
             runs: Sequence[dict[str, Any]], same: str, different: str) -> Claim:
    """An unresolved claim that compares two runs alike but for one setting, where the runs
    hold no such pair."""
    return _claim(cid, source, text, quantity, published, math.nan, math.nan,
                  [c["info"] for c in runs], force_unresolved=True,
                  reason=f"no two layered chutes at the same {same} and different {different}")


def _combine(values: Sequence[float], errors: Sequence[float]) -> tuple[float, float, str]:
    """Inverse-variance mean with the Birge inflation (:func:`combine_runs`); a note."""
    v = np.asarray(values, float)
    e = np.asarray(errors, float)
    ok = np.isfinite(v) & np.isfinite(e) & (e > 0)
    if not ok.any():
        return math.nan, math.nan, "no run with a finite error"
    c = combine_runs(v[ok], e[ok])
    note = f"{c.n_runs} runs"
    if c.dof > 0:
        note += f", Birge ratio {c.birge:.2g}" + (" (error inflated)" if c.inflated else "")
        note += f", largest weight {c.max_weight:.0%}"
    return c.mean, c.err, note


# --------------------------------------------------------------------------- fits
def fit_power_law(x: Sequence[float], y: Sequence[float], y_err: Sequence[float] | None = None
                  ) -> tuple[float, float, float, float]:
    """Weighted straight line ``log y = log a + n log x``: ``(n, n_err, a, a_err)``.

    Relative errors ``y_err / y`` weight the points; the covariance is scaled by the reduced
    chi^2 when it exceeds 1 (scatter beyond the errors). Needs >= 2 positive points with
    distinct ``x``; two points give the exact line with the propagated error.
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    s = np.ones_like(y) if y_err is None else np.abs(np.asarray(y_err, float) / y)
    ok = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0) & np.isfinite(s) & (s > 0)
    if ok.sum() < 2 or np.ptp(np.log(x[ok])) == 0:
        raise ValueError(f"fit_power_law: need >= 2 positive points with distinct x, "
                         f"got {int(ok.sum())}")
    lx, ly, w = np.log(x[ok]), np.log(y[ok]), 1.0 / s[ok] ** 2
    A = np.stack([np.ones_like(lx), lx], 1)
    cov = np.linalg.inv(A.T @ (w[:, None] * A))
    coef = cov @ A.T @ (w * ly)
    dof = int(ok.sum()) - 2
    if dof > 0:
        chi2 = float(np.sum(w * (ly - A @ coef) ** 2) / dof)
        cov = cov * max(1.0, chi2)
    a = float(np.exp(coef[0]))
    return float(coef[1]), float(np.sqrt(cov[1, 1])), a, float(a * np.sqrt(cov[0, 0]))


def fit_s_profile(zeta: Sequence[float], c: Sequence[float], *, c_mean: float | None = None,
                  c_err: Sequence[float] | None = None) -> tuple[float, float]:
    """Péclet number of a steady profile by Gray 2018 eq. 15 (:func:`continuum.exact.s_profile`,
    ``H = 1``): ``(Pe, Pe_err)`` from a least-squares fit of ``c(zeta)``, ``zeta`` the height
    above the base over the bed depth. ``c_mean`` defaults to the profile's mean. Large grains
    on top give ``Pe > 0``; an inverted (large below) profile ``Pe < 0``.
    """
    from continuum import exact

    z, cc = np.asarray(zeta, float), np.asarray(c, float)
    ok = np.isfinite(z) & np.isfinite(cc)
    if ok.sum() < 3:
        raise ValueError(f"fit_s_profile: need >= 3 finite points, got {int(ok.sum())}")
    z, cc = z[ok], cc[ok]
    cm = float(np.clip(np.mean(cc) if c_mean is None else c_mean, 1e-3, 1 - 1e-3))

    def model(zz: np.ndarray, pe: float) -> np.ndarray:
        if abs(pe) < 1e-6:
            return np.full_like(zz, cm)
        if pe > 0:
            return exact.s_profile(zz, S=pe, D=1.0, c_mean=cm)
        return 1.0 - exact.s_profile(zz, S=-pe, D=1.0, c_mean=1.0 - cm)

    sig = None if c_err is None else np.maximum(np.asarray(c_err, float)[ok], 1e-6)
    best = None
    for p0 in (-20.0, -5.0, 5.0, 20.0):
        try:
            popt, pcov = curve_fit(model, z, cc, p0=[p0], sigma=sig,
                                   absolute_sigma=sig is not None, bounds=(-200, 200))
        except RuntimeError:
            continue
        r = float(np.sum(((model(z, popt[0]) - cc) / (1 if sig is None else sig)) ** 2))
        if best is None or r < best[0]:
            best = (r, float(popt[0]), float(np.sqrt(pcov[0, 0])))
    if best is None:
        raise ValueError("fit_s_profile: the fit did not converge")
    return best[1], best[2]


def fit_bagnold_exponent(zeta: Sequence[float], v: Sequence[float]) -> tuple[float, float]:
    """Exponent ``n`` of ``v = v_b + (v_s - v_b) [1 - (1 - zeta)^n]`` (Bagnold: ``n = 3/2``),
    ``zeta`` the height above the base over the flow depth: ``(n, n_err)``."""
    z, vv = np.asarray(zeta, float), np.asarray(v, float)
    ok = np.isfinite(z) & np.isfinite(vv) & (z >= 0) & (z <= 1)
    if ok.sum() < 4:
        raise ValueError(f"fit_bagnold_exponent: need >= 4 points in the bed, got {int(ok.sum())}")
    z, vv = z[ok], vv[ok]

    def model(zz: np.ndarray, vb: float, vs: float, n: float) -> np.ndarray:
        return vb + (vs - vb) * (1.0 - (1.0 - zz) ** n)

    popt, pcov = curve_fit(model, z, vv, p0=[vv.min(), vv.max(), 1.5],
                           bounds=([-np.inf, -np.inf, 0.3], [np.inf, np.inf, 6.0]))
    return float(popt[2]), float(np.sqrt(pcov[2, 2]))


def series_steady(t: Sequence[float], y: Sequence[float], *, observable: str = ""
                  ) -> tuple[bool, str, int | None]:
    """``(steady, note, first_index)`` of a time series by the project's steady-state detector
    (:func:`postprocess.steady.steady_window`: MSER start, slope within its correlated noise);
    a series too short to test counts as not steady, and says so."""
    from postprocess.steady import steady_window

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


# --------------------------------------------------------------------------- Bancroft & Johnson
def shear_cell_claims(runs: Sequence[Mapping[str, Any]], *, i_max: float = 0.5,
                      b_tilde_window: tuple[float, float] = (1e-3, 1e-2)) -> list[Claim]:
    """Bancroft & Johnson 2021 claims from shear-cell records.

    Each record: ``info`` (:class:`RunInfo`), ``kappa``, ``kappa_err``, ``I``, ``I_err``, ``B``,
    ``phi``, ``phi_rising``, ``size_ratio``, ``w_p_scaled`` (+ ``_err``), ``p_scaled = p /
    (rho* d^2 gdot^2)`` (+ ``_err``), ``Dz_scaled``, ``Dy_scaled`` (+ ``_err``). Runs with
    ``I > i_max`` are left out of kappa, the drag exponent and D_z (the paper's range).
    """
    P_kappa = Published("value", 0.17, 0.03, text="0.17 ± 0.03")
    P_indep = Published("value", 0.0, 0.03, text="0 (independent of φ_r) ± 0.03")
    P_lin = Published("value", 1.0, 0.1, text="1 (w_p ∝ B̃; read as exponent 1 ± 0.1)")
    P_drag = Published("value", 1.74, 0.11, text="1.74 ± 0.11 over ≥ a decade of I < 0.5")
    P_dz = Published("value", 0.05, 0.015, text="≈ 0.05 (read as ± 0.015)")
    P_dy = Published("below", 1.0, text="D_y/D_z < 1")
    P_p = Published("value", -2.0, 0.2, text="−2 (p ∝ (Φ_c − Φ)^−2; read as ± 0.2)")
    spec = [("bj-kappa", "κ = 0.17 ± 0.03 for monodisperse grains", "κ", P_kappa),
            ("bj-kappa-rising", "κ independent of the rising fraction φ_r",
             "κ(φ_r max) − κ(φ_r min)", P_indep),
            ("bj-linear-B", "percolation velocity linear in B̃ in 1e-3 ≤ B̃ ≤ 1e-2",
             "exponent of w_p/(d γ̇) against B̃", P_lin),
            ("bj-drag-exponent", "drag c = γ̇/(κ I^1.74) over at least a decade of I below 0.5",
             "exponent of w_p γ̇/b_r against I", P_drag),
            ("bj-Dz", "D_z/(d² γ̇) ≈ 0.05", "D_z/(d̄² γ̇)", P_dz),
            ("bj-Dy", "D_y below D_z", "D_y/D_z", P_dy),
            ("bj-pressure", "p ∝ (Φ_c − Φ)^−2", "exponent of p/(ρ d² γ̇²) against Φ_c − Φ",
             P_p)]
    if not runs:
        return [_missing(c, BJ2021, t, q, p, "shear cell") for c, t, q, p in spec]

    def _bj(k: int, value: float, err: float, used: Sequence[RunInfo], **kw: Any) -> Claim:
        cid, text, quantity, pub = spec[k]
        return _claim(cid, BJ2021, text, quantity, pub, value, err, used, **kw)

    info = [r["info"] for r in runs]
    inside = [r for r in runs if r["I"] <= i_max]
    out: list[Claim] = []
    # kappa
    k, ke, note = _combine([r["kappa"] for r in inside], [r["kappa_err"] for r in inside])
    excl = len(runs) - len(inside)
    note += f"; {excl} run(s) with I > {i_max} left out" if excl else ""
    out.append(_bj(0, k, ke, [r["info"] for r in inside] or info,
                      note=note))
    # rising fraction
    phis = sorted({round(float(r["phi_rising"]), 3) for r in inside})
    if len(phis) >= 2:
        lo = [r for r in inside if round(float(r["phi_rising"]), 3) == phis[0]]
        hi = [r for r in inside if round(float(r["phi_rising"]), 3) == phis[-1]]
        k0, e0, _ = _combine([r["kappa"] for r in lo], [r["kappa_err"] for r in lo])
        k1, e1, _ = _combine([r["kappa"] for r in hi], [r["kappa_err"] for r in hi])
        out.append(_bj(1, k1 - k0, math.hypot(e0, e1),
                          [r["info"] for r in lo + hi],
                          note=f"κ = {format_value(k0, e0)} at φ_r = {phis[0]:g}, "
                               f"{format_value(k1, e1)} at φ_r = {phis[-1]:g}"))
    else:
        out.append(_bj(1, math.nan, math.nan, info, force_unresolved=True,
                          reason=f"one rising fraction only (φ_r = {phis})"))
    # w_p linear in B-tilde, per solid fraction, then combined
    exps, errs, used = [], [], []
    for phi in sorted({round(float(r["phi"]), 3) for r in runs}):
        grp = [r for r in runs if round(float(r["phi"]), 3) == phi and r["w_p_scaled"] > 0]
        bt = [r["B_tilde"] for r in grp]
        if len(grp) >= 2 and np.ptp(np.log(bt)) > 0.3:
            n, ne, _, _ = fit_power_law(bt, [r["w_p_scaled"] for r in grp],
                                        [r["w_p_scaled_err"] for r in grp])
            exps.append(n)
            errs.append(ne)
            used += grp
    if exps:
        n, ne, note = _combine(exps, errs)
        bts = [r["B_tilde"] for r in used]
        outside = [b for b in bts if not b_tilde_window[0] <= b <= b_tilde_window[1]]
        note = f"B̃ {min(bts):.2g}–{max(bts):.2g}; " + note
        reason = (f"{len(outside)} run(s) outside the window {b_tilde_window[0]:g}–"
                  f"{b_tilde_window[1]:g}" if outside else "")
        out.append(_bj(2, n, ne, [r["info"] for r in used], note=note,
                          reason=reason))
    else:
        out.append(_bj(2, math.nan, math.nan, info, force_unresolved=True,
                          reason="no solid fraction with two buoyancies a factor ≥ 1.35 apart "
                                 "and a positive w_p"))
    # drag exponent: w_p gdot / b_r = kappa I^n  (w_p_scaled / B)
    grp = [r for r in inside if r["w_p_scaled"] > 0]
    Is = [r["I"] for r in grp]
    if len(grp) >= 2 and np.ptp(np.log(Is)) > 0:
        y = [r["w_p_scaled"] / r["B"] for r in grp]
        ye = [r["w_p_scaled_err"] / r["B"] for r in grp]
        n, ne, _, _ = fit_power_law(Is, y, ye)
        span = max(Is) / min(Is)
        note = f"I {min(Is):.2g}–{max(Is):.2g} (factor {span:.2g})"
        out.append(_bj(3, n, ne, [r["info"] for r in grp], note=note,
                          force_unresolved=span < 10,
                          reason=f"I spans a factor {span:.2g}, less than the decade the "
                                 "claim needs" if span < 10 else ""))
    else:
        out.append(_bj(3, math.nan, math.nan, info, force_unresolved=True,
                          reason="fewer than two inertial numbers below 0.5 with w_p > 0"))
    # diffusivities
    dz, dze, note = _combine([r["Dz_scaled"] for r in inside], [r["Dz_scaled_err"] for r in inside])
    out.append(_bj(4, dz, dze, [r["info"] for r in inside] or info,
                      note=note))
    ratio = [r["Dy_scaled"] / r["Dz_scaled"] for r in runs]
    ratio_e = [abs(q) * math.hypot(r["Dy_scaled_err"] / r["Dy_scaled"],
                                   r["Dz_scaled_err"] / r["Dz_scaled"])
               for q, r in zip(ratio, runs, strict=True)]
    q, qe, note = _combine(ratio, ratio_e)
    out.append(_bj(5, q, qe, info, note=note))
    # pressure against the distance from the critical packing
    phic = [phi_critical(float(r.get("size_ratio", 1.0))) for r in runs]
    dphi = [pc - r["phi"] for pc, r in zip(phic, runs, strict=True)]
    grp = [(d, r) for d, r in zip(dphi, runs, strict=True) if d > 0]
    if len({round(d, 4) for d, _ in grp}) >= 2:
        n, ne, _, _ = fit_power_law([d for d, _ in grp], [r["p_scaled"] for _, r in grp],
                                    [r["p_scaled_err"] for _, r in grp])
        out.append(_bj(6, n, ne, [r["info"] for _, r in grp],
                          note=f"Φ_c = {phic[0]:.3f} (Bancroft & Johnson 2021 table 2); "
                               f"Φ_c − Φ {min(d for d, _ in grp):.3f}–"
                               f"{max(d for d, _ in grp):.3f}"))
    else:
        out.append(_bj(6, math.nan, math.nan, info, force_unresolved=True,
                          reason="fewer than two solid fractions below Φ_c"))
    return out


# --------------------------------------------------------------------------- 3D chute
def _final(t: np.ndarray, a: np.ndarray, frac: float = 0.25) -> tuple[float, float]:
    """Mean of the last ``frac`` of a series and its error (4 blocks, or the std when short)."""
    n = max(4, round(frac * a.size))
    tail = a[-n:]
    blocks = np.array_split(tail, 4)
    means = np.array([b.mean() for b in blocks if b.size])
    return float(tail.mean()), float(means.std(ddof=1) / math.sqrt(means.size))


def _relaxation_rate(t: np.ndarray, a: np.ndarray) -> tuple[float, float]:
    """``(1/tau, err)`` of ``a(t) = a_f + (a_0 - a_f) exp(-t/tau)`` fitted to a series; the
    covariance is scaled by the residuals (``curve_fit``'s default)."""
    t, a = np.asarray(t, float) - float(t[0]), np.asarray(a, float)
    ok = np.isfinite(a)
    if ok.sum() < 4 or np.ptp(t) == 0:
        return math.nan, math.nan

    def model(tt: np.ndarray, a0: float, af: float, rate: float) -> np.ndarray:
        return af + (a0 - af) * np.exp(-rate * tt)

    span = float(np.ptp(t))
    try:
        popt, pcov = curve_fit(model, t[ok], a[ok], p0=[a[ok][0], a[ok][-1], 3.0 / span],
                               bounds=([-1, -1, 0.01 / span], [2, 2, 1e3 / span]),
                               maxfev=20000)
    except RuntimeError:
        return math.nan, math.nan
    err = float(np.sqrt(pcov[2, 2])) if np.isfinite(pcov[2, 2]) else math.nan
    return float(popt[2]), err


def chute_claims(chutes: Sequence[Mapping[str, Any]]) -> list[Claim]:
    """Claims of the LIGGGHTS chute study from 3D chute records.

    Each record: ``info`` (:class:`RunInfo`, time in ``sqrt(d/g)``), ``angle``, ``friction``,
    ``initial`` (``layered``/``mixed``), ``t`` (scaled), ``alpha`` (eq. 5), and optionally
    ``contacts_small_sinking``, ``contacts_large_rising`` (mean contacts per tracked grain,
    arrays over the tracked grains).
    """
    P_inv = Published("above", 0.5, text="inverts: α → > 0.5 (large on top)")
    P_fast = Published("above", 0.0, text="faster rise (1/τ) on the steeper slope (> 0)")
    P_fric = Published("above", 0.0, text="final α larger for the larger friction (> 0)")
    P_cont = Published("above", 0.0, text="rising large grains have more contacts (> 0)")
    src = CHUTE3D
    layered = [c for c in chutes if c.get("initial") == "layered"]
    out: list[Claim] = []
    if not layered:
        for cid, text, q, p in (
                ("chute-inverts", "a layered bed (large below small) mixes, then inverts",
                 "final α", P_inv),
                ("chute-slope", "α(t) rises faster on steeper slopes", "Δ(dα/dt)", P_fast),
                ("chute-friction", "final α grows with the friction coefficient", "Δα_final",
                 P_fric),
                ("chute-contacts", "tracked small grains sink with fewer contacts than rising "
                 "large ones", "contacts large − small", P_cont)):
            out.append(_missing(cid, src, text, q, p, "3D chute from a layered start"))
        return out
    finals = {}
    for c in layered:
        finals[c["info"].case] = _final(np.asarray(c["t"]), np.asarray(c["alpha"]))
    # inversion: the reference run (lowest friction, lowest angle first, else the only one)
    v = [finals[c["info"].case] for c in layered]
    best = int(np.argmax([x[0] for x in v]))
    out.append(_claim("chute-inverts", src, "a layered bed (large below small) mixes, then "
                      "inverts", "final α (mean of the last quarter)", P_inv, v[best][0],
                      v[best][1], [layered[best]["info"]],
                      note="; ".join(f"{c['info'].case}: α_end = "
                                     f"{format_value(*finals[c['info'].case])}"
                                     for c in layered)))
    # slope: same friction, two angles
    pair = _pair(layered, "angle", "friction")
    if pair:
        lo, hi = pair
        r0 = _relaxation_rate(np.asarray(lo["t"]), np.asarray(lo["alpha"]))
        r1 = _relaxation_rate(np.asarray(hi["t"]), np.asarray(hi["alpha"]))
        out.append(_contrast("chute-slope", src, "α(t) rises faster on steeper slopes",
                             "1/τ of α(t) = α_f + (α_0 − α_f) e^(−t/τ), steep − shallow",
                             P_fast, (lo, r0), (hi, r1),
                             note=f"θ = {lo['angle']:g}°: {format_value(*r0)}, "
                                  f"θ = {hi['angle']:g}°: {format_value(*r1)} per √(d/g)"))
    else:
        out.append(_no_pair("chute-slope", src, "α(t) rises faster on steeper slopes",
                            "Δ(dα/dt)", P_fast, layered, "friction", "slopes"))
    pair = _pair(layered, "friction", "angle")
    if pair:
        lo, hi = pair
        f0, f1 = finals[lo["info"].case], finals[hi["info"].case]
        out.append(_contrast("chute-friction", src,
                             "final α grows with the friction coefficient",
                             "final α, high − low friction", P_fric, (lo, f0), (hi, f1),
                             note=f"μ = {lo['friction']:g}: {format_value(*f0)}, "
                                  f"μ = {hi['friction']:g}: {format_value(*f1)}"))
    else:
        out.append(_no_pair("chute-friction", src, "final α grows with the friction coefficient",
                            "Δα_final", P_fric, layered, "slope", "frictions"))
    tracked = [c for c in layered if c.get("contacts_small_sinking") is not None]
    if tracked:
        c = tracked[0]
        s = np.asarray(c["contacts_small_sinking"], float)
        lg = np.asarray(c["contacts_large_rising"], float)
        if s.size >= 2 and lg.size >= 2:
            d = float(lg.mean() - s.mean())
            e = math.hypot(lg.std(ddof=1) / math.sqrt(lg.size), s.std(ddof=1) / math.sqrt(s.size))
        else:
            d, e = math.nan, math.nan
        out.append(_claim("chute-contacts", src, "tracked small grains sink with fewer contacts "
                          "than rising large ones", "mean contacts, rising large − sinking small",
                          P_cont, d, e, [c["info"]],
                          note=f"{lg.size} large, {s.size} small grains tracked; "
                               f"{lg.mean():.2f} vs {s.mean():.2f} contacts"))
    else:
        out.append(_missing("chute-contacts", src, "tracked small grains sink with fewer "
                            "contacts than rising large ones", "contacts large − small", P_cont,
                            "tracked grains of a layered 3D chute"))
    return out


def _pair(runs: Sequence[Mapping[str, Any]], key: str, same: str
          ) -> tuple[Mapping[str, Any], Mapping[str, Any]] | None:
    """Two runs with equal ``same`` and the most different ``key`` (low, high), or None."""
    best = None
    for a in runs:
        for b in runs:
            wider = best is None or b[key] - a[key] > best[1][key] - best[0][key]
            if a[same] == b[same] and b[key] > a[key] and wider:
                best = (a, b)
    return best


# --------------------------------------------------------------------------- 2D chute
def chute2d_claims(runs: Sequence[Mapping[str, Any]], *, c_max: float = 0.7) -> list[Claim]:
    """Claims of the 2D contact-dynamics chute study from 2D chute records.

    Each record: ``info``, ``large_fraction``, ``angle``, ``c_large (T, Z)``, ``qp_large (T, Z)``,
    ``qp_small (T, Z)`` (intrinsic q/p of contacts with >= 1 large / small grain), ``steady``
    (index of the first steady window) and ``I``, ``mu`` ``(T, Z)`` for the affine mu(I) fit.
    """
    P_qp = Published("above", 0.0, text="q/p(large) − q/p(small) > 0 for c < 0.7")
    P_mu = Published("above", 0.0, text="dμ_s/dΦ > 0 (0.295 → 0.345 for Φ = 0 → 0.9)")
    src = CHUTE2D
    if not runs:
        return [_missing("chute2d-qp", src, "q/p of contacts with large grains above that of "
                         "small grains for a large fraction below 0.7", "Δ(q/p)", P_qp,
                         "2D chute"),
                _missing("chute2d-qp-contacts", src, "q/p of contacts with at least one large "
                         "grain above that of small–small contacts (bulk large fraction below "
                         "0.7)", "Δ(q/p)", Published("above", 0.0), "2D chute"),
                _missing("chute2d-mu_s", src, "μ_s of the affine μ(I) fit rises with the large "
                         "fraction", "dμ_s/dΦ", P_mu, "2D chute")]
    out = []
    diffs = []
    for r in runs:
        s = slice(int(r.get("steady", 0) or 0), None)
        c = np.asarray(r["c_large"])[s]
        d = np.asarray(r["qp_large"])[s] - np.asarray(r["qp_small"])[s]
        sel = np.isfinite(d) & np.isfinite(c) & (c > 0.05) & (c < c_max)
        per_window = [float(np.mean(d[w][sel[w]])) for w in range(d.shape[0]) if sel[w].any()]
        diffs.extend(per_window)
    diffs_a = np.asarray(diffs)
    if diffs_a.size >= 2:
        v, e = float(diffs_a.mean()), float(diffs_a.std(ddof=1) / math.sqrt(diffs_a.size))
    else:
        v, e = math.nan, math.nan
    out.append(_claim("chute2d-qp", src, "q/p of contacts with large grains above that of "
                      "small grains for a large fraction below 0.7",
                      "q/p(≥ 1 large) − q/p(≥ 1 small), steady windows, bins with "
                      f"0.05 < c < {c_max:g}", P_qp, v, e, [r["info"] for r in runs],
                      note=f"{diffs_a.size} window means"))
    # the same comparison from the contacts themselves: >= 1 large grain against small-small
    P_ss = Published("above", 0.0, text="q/p(≥ 1 large) − q/p(small–small) > 0 (c < 0.7)")
    text_ss = ("q/p of contacts with at least one large grain above that of small–small "
               "contacts (bulk large fraction below 0.7)")
    per_run, used = [], []
    for r in runs:
        qc = r.get("qp_contacts")
        if qc is None or float(r["large_fraction"]) >= c_max:
            continue
        d = np.asarray(qc["large"], float) - np.asarray(qc["small_small"], float)
        d = d[np.isfinite(d)]
        if d.size >= 4:
            blocks = np.array([b.mean() for b in np.array_split(d, 4)])
            per_run.append((float(d.mean()), float(blocks.std(ddof=1) / 2.0)))
            used.append(r["info"])
    if per_run:
        v, e, note = _combine([m for m, _ in per_run], [max(s, 1e-12) for _, s in per_run])
        out.append(_claim("chute2d-qp-contacts", src, text_ss,
                          "box-wide q/p(≥ 1 large) − q/p(small–small), steady frames", P_ss,
                          v, e, used, note=note + " (4 blocks of frames per run)"))
    else:
        out.append(_missing("chute2d-qp-contacts", src, text_ss, "Δ(q/p)", P_ss,
                            "2D chute with contacts and a large fraction below 0.7"))
    # mu_s(Phi): affine fit per large fraction over the steady interior points of all slopes
    by_frac: dict[float, list[Mapping[str, Any]]] = {}
    for r in runs:
        by_frac.setdefault(round(float(r["large_fraction"]), 3), []).append(r)
    fr, mus, mues, angles = [], [], [], []
    for phi, grp in sorted(by_frac.items()):
        I_pts, mu_pts = [], []
        for r in grp:
            s = slice(int(r.get("steady", 0) or 0), None)
            ii, mm = np.asarray(r["I"])[s], np.asarray(r["mu"])[s]
            ok = np.isfinite(ii) & np.isfinite(mm) & (ii > 0)
            I_pts.append(ii[ok])
            mu_pts.append(mm[ok])
        Iv, muv = np.concatenate(I_pts), np.concatenate(mu_pts)
        angles.append(len({r["angle"] for r in grp}))
        if Iv.size >= 3 and np.ptp(Iv) > 0:
            mu_s, _, cov = fit_mu_I_affine(Iv, muv)
            fr.append(phi)
            mus.append(mu_s)
            mues.append(float(np.sqrt(cov[0, 0])))
    note = ", ".join(f"μ_s({p:g}) = {format_value(m, e)}"
                     for p, m, e in zip(fr, mus, mues, strict=True))
    if len(fr) >= 2:
        w = 1.0 / np.maximum(np.asarray(mues), 1e-9) ** 2
        A = np.stack([np.ones(len(fr)), fr], 1)
        cov = np.linalg.inv(A.T @ (w[:, None] * A))
        coef = cov @ A.T @ (w * np.asarray(mus))
        single = min(angles) < 2
        out.append(_claim("chute2d-mu_s", src, "μ_s of the affine μ(I) fit rises with the large "
                          "fraction", "dμ_s/dΦ (weighted line through μ_s(Φ))", P_mu,
                          float(coef[1]), float(np.sqrt(cov[1, 1])), [r["info"] for r in runs],
                          note=note, force_unresolved=single,
                          reason="one slope per fraction: a steady chute has μ = tan θ at "
                                 "every depth, so μ_s is not identified" if single else ""))
    else:
        out.append(_claim("chute2d-mu_s", src, "μ_s of the affine μ(I) fit rises with the large "
                          "fraction", "dμ_s/dΦ", P_mu, math.nan, math.nan,
                          [r["info"] for r in runs], note=note, force_unresolved=True,
                          reason="fewer than two large fractions with a μ(I) fit"))
    return out


# --------------------------------------------------------------------------- poster / Gray
def continuum_claims(comparisons: Sequence[Mapping[str, Any]], *, min_change: float = 0.05
                     ) -> list[Claim]:
    """The coupled continuum against the DEM concentration (poster): one row per compared case.

    Record: ``info``, ``rms_c`` (continuum error), ``rms_c_static`` (error of a model that does
    not segregate). The claim: the continuum beats that baseline at least twofold (ratio < 0.5).
    A DEM that changed by less than ``min_change`` rms is not resolved (nothing to predict).
    """
    P = Published("below", 0.5, text="rms_c / rms_c(no segregation) < 0.5")
    out = []
    if not comparisons:
        return [_missing("continuum-profiles", POSTER, "DEM concentration profiles follow the "
                         "coupled continuum model", "rms ratio", P, "compared case")]
    for c in comparisons:
        base = float(c["rms_c_static"])
        ratio = float(c["rms_c"]) / base if base > 0 else math.nan
        small = base < min_change
        out.append(_claim(f"continuum-{c['info'].case}", POSTER,
                          "DEM concentration profiles at sample times follow the coupled "
                          f"continuum model ({c['info'].case})",
                          "rms_c / rms_c(no segregation)", P, ratio, 0.0, [c["info"]],
                          note=f"rms_c = {c['rms_c']:.3g}, no-segregation baseline "
                               f"{base:.3g}", force_unresolved=small,
                          reason=(f"the DEM barely segregated (rms change {base:.3g} < "
                                  f"{min_change:g}): nothing to predict" if small else
                                  "the continuum does not beat the no-segregation baseline "
                                  "twofold")))
    return out


def bagnold_claim(chutes: Sequence[Mapping[str, Any]]) -> Claim:
    """Bagnold velocity profile at steady state (poster): exponent of the DEM profile.

    Record: ``info``, ``zeta`` (height above the base / flow depth), ``v`` (steady mean
    downslope velocity). The first record with a profile is used.
    """
    P = Published("value", 1.5, 0.15, text="3/2 (Bagnold; read as ± 0.15)")
    text = "Bagnold velocity profile at steady state"
    for c in chutes:
        try:
            n, ne = fit_bagnold_exponent(c["zeta"], c["v"])
        except (ValueError, RuntimeError):
            continue
        return _claim("poster-bagnold", POSTER, text,
                      "n of v = v_b + (v_s − v_b)[1 − (1 − ζ)^n]", P, n, ne, [c["info"]],
                      reason="thin bed: the base layer and free surface take a large share "
                             "of the depth")
    return _missing("poster-bagnold", POSTER, text, "n", P, "chute with a velocity profile")


def annular_claims(runs: Sequence[Mapping[str, Any]]) -> list[Claim]:
    """Annular cell (poster): large grains gather at the top near the inner wall.

    Record: ``info``, ``which`` (``DEM`` / ``continuum``), ``top_inner``, ``top_outer``
    (c_large means of the upper half of the bed, inner / outer half of the gap, per window of
    the steady part: arrays). The value is their difference.
    """
    P = Published("above", 0.0, text="c(top, inner) − c(top, outer) > 0")
    if not runs:
        return [_missing("annular-inner-top", POSTER, "large grains gather at the top near the "
                         "inner wall", "Δc", P, "annular cell")]
    out = []
    for r in runs:
        d = np.asarray(r["top_inner"], float) - np.asarray(r["top_outer"], float)
        d = d[np.isfinite(d)]
        if d.size >= 2:
            v, e = float(d.mean()), float(d.std(ddof=1) / math.sqrt(d.size))
        elif d.size == 1:
            v, e = float(d[0]), 0.0
        else:
            v, e = math.nan, math.nan
        out.append(_claim(f"annular-inner-top-{r['which']}", POSTER,
                          f"large grains gather at the top near the inner wall ({r['which']})",
                          "c_large(top, inner) − c_large(top, outer)", P, v, e, [r["info"]],
                          note=f"{d.size} windows"))
    return out


def peclet_claim(chutes: Sequence[Mapping[str, Any]]) -> Claim:
    """Gray 2018: Péclet number from the steady chute profile by eq. 15, beside 11-19.

    Record: ``info``, ``zeta`` (height above the base / bed depth), ``c`` (steady mean
    c_large), ``c_err``. The run with the largest |Pe| / err is reported.
    """
    P = Published("range", lo=11.0, hi=19.0, text="11–19 (chute experiments quoted by Gray 2018)")
    text = "the steady chute profile fitted by eq. 15 gives a Péclet number"
    best = None
    for c in chutes:
        try:
            pe, pe_err = fit_s_profile(c["zeta"], c["c"], c_err=c.get("c_err"))
        except (ValueError, RuntimeError):
            continue
        if not (math.isfinite(pe_err) and pe_err > 0):
            continue
        score = abs(pe) / pe_err
        if best is None or score > best[0]:
            best = (score, pe, pe_err, c)
    if best is None:
        return _missing("gray-peclet", GRAY2018, text, "Pe", P, "chute with a steady profile")
    _, pe, pe_err, c = best
    return _claim("gray-peclet", GRAY2018, text, "Pe = S H / D (eq. 15 fit)", P, pe, pe_err,
                  [c["info"]], reason="experiments (Wiederseiner et al. 2011) at other size "
                  "ratios and depths; a DEM bed of a few tens of grains is far thinner")


# --------------------------------------------------------------------------- records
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


def shear_record(meas: Mapping[str, Any], fields: Mapping[str, Any], case: Mapping[str, Any],
                 case_id: str, n_grains: int,
                 thermo: tuple[Sequence[float], Sequence[float]] | None = None
                 ) -> dict[str, Any]:
    """A :func:`shear_cell_claims` record from a shear cell's measurements (``drag``,
    ``diffusivity``), fields (``t``, ``pressure``: the steadiness test) and case."""
    dr, df = meas["drag"], meas["diffusivity"]
    gd, d = float(dr["gdot"]), float(dr["d_bar"])
    steady, note, _ = steadiness(meas, fields["t"], thermo=thermo,
                                 series=np.nanmean(fields["pressure"], axis=-1),
                                 observable="KE" if thermo is not None else "pressure")
    s = float(case["grains"].get("size_ratio", 1.0))
    phic = phi_critical(min(max(s, 1.0), 2.0))
    scale_p = dr["rho_star"] * d**2 * gd**2
    scale_d = d**2 * gd
    return {"info": run_info(case_id, case, n_grains, steady=steady, steady_note=note,
                             meas=meas),
            "kappa": dr["kappa"], "kappa_err": dr["kappa_err"], "I": dr["I"],
            "I_err": dr["I_err"], "B": dr["B"],
            "B_tilde": dr["B"] * max(phic - dr["phi"], 0.0) ** 1.75,
            "phi": dr["phi"], "phi_rising": dr["phi_rising"], "size_ratio": s,
            "w_p_scaled": dr["w_p_scaled"], "w_p_scaled_err": dr["w_p_scaled_err"],
            "p_scaled": dr["p"] / scale_p, "p_scaled_err": dr["p_err"] / scale_p,
            "Dz_scaled": df["D_z"] / scale_d, "Dz_scaled_err": df["D_z_err"] / scale_d,
            "Dy_scaled": df["D_y"] / scale_d, "Dy_scaled_err": df["D_y_err"] / scale_d}


def chute_record(meas: Mapping[str, Any], fields: Mapping[str, Any], case: Mapping[str, Any],
                 case_id: str, n_grains: int, *, margin: int = 2,
                 thermo: tuple[Sequence[float], Sequence[float]] | None = None
                 ) -> dict[str, Any]:
    """A chute record (3D or 2D) for :func:`chute_claims`, :func:`chute2d_claims`,
    :func:`peclet_claim` and :func:`bagnold_claim`.

    Steady when the mean-flow kinetic energy is steady (:func:`series_steady`) and, from a
    layered start, alpha(t) too (``segregation.steady_index``). Profiles are averaged over the
    steady windows (the last half when none); ``zeta`` is the height above the base over the
    bed depth (the field's bin edges span the bed); ``margin`` bins at each end are left out
    of the mu(I) points.
    """
    info0 = run_info(case_id, case, n_grains, meas=meas)
    tau = math.sqrt(float(case["grains"]["d_small"]) / _gravity(case))
    t = np.asarray(fields["t"], float)
    ke = kinetic_energy_series(fields)
    layered = case["cell"].get("initial") == "layered"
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
        "angle": float(case["cell"]["angle_deg"]),
        "friction": float(case["contact"]["friction"]),
        "initial": case["cell"].get("initial"),
        "large_fraction": float(case["grains"]["volume_fractions"]["large"]),
        "zeta": zeta, "c": np.nanmean(c, axis=0),
        "c_err": np.nanstd(c, axis=0, ddof=1) / math.sqrt(nw) if nw > 1 else None,
        "v": np.nanmean(np.asarray(fields["velocity"], float)[first:, :, 0], axis=0),
        "t_ke": (t - t[0]) / tau, "ke": ke, "steady_index": idx,
    }
    if seg:
        ts = np.asarray(seg["t"], float)
        rec["t"] = (ts - ts[0]) / tau
        rec["alpha"] = np.asarray(seg["alpha"], float)
    if "intrinsic_q_over_p" in fields:
        qp = np.asarray(fields["intrinsic_q_over_p"], float)
        inner = slice(margin, -margin if margin else None)
        rec.update({"steady": first, "c_large": np.asarray(fields["c_large"])[:, inner],
                    "qp_large": qp[_species_index(fields, "large")][:, inner],
                    "qp_small": qp[_species_index(fields, "small")][:, inner],
                    "I": np.asarray(fields["inertial_number"])[:, inner],
                    "mu": np.asarray(fields["mu"])[:, inner]})
    return rec


def _gravity(case: Mapping[str, Any]) -> float:
    return float(case["run"].get("gravity") or (9.81 if case.get("units") == "si" else 1.0))


def annular_records(fields: Mapping[str, Any], continuum_c: np.ndarray | None,
                    case: Mapping[str, Any], case_id: str, n_grains: int,
                    meas: Mapping[str, Any] | None = None,
                    thermo: tuple[Sequence[float], Sequence[float]] | None = None
                    ) -> list[dict[str, Any]]:
    """:func:`annular_claims` records (DEM, and the continuum when given) from annular fields
    ``c_large (T, nr, nz)``, ``phi``, ``r``, ``z``: upper half of the bed (bins with phi above
    half its maximum), inner / outer half of the gap, the windows of the last half."""
    r, z = np.asarray(fields["r"], float), np.asarray(fields["z"], float)
    phi = np.nan_to_num(np.asarray(fields["phi"], float))
    t = np.asarray(fields["t"], float)
    steady, note, idx = steadiness(meas or {}, t, thermo=thermo,
                                   series=kinetic_energy_series(fields), ignore=("alpha",))
    info0 = run_info(case_id, case, n_grains, meas=meas)
    info = RunInfo(case_id, info0.grains, info0.duration, info0.unit, steady, note)
    first = idx if (steady and idx is not None) else t.size // 2
    bed = phi[-1] > 0.5 * phi[-1].max()
    zs = z[np.any(bed, axis=0)]
    top = z >= 0.5 * (zs.min() + zs.max()) if zs.size else np.zeros(z.size, bool)
    inner = r < 0.5 * (r.min() + r.max())
    out = []
    for which, c in (("DEM", np.asarray(fields["c_large"], float)), ("continuum", continuum_c)):
        if c is None:
            continue
        c = np.asarray(c, float)[first:] if c.shape[0] == t.size else np.asarray(c, float)[-1:]
        m_in = bed & inner[:, None] & top[None, :]
        m_out = bed & ~inner[:, None] & top[None, :]
        ti = [float(np.nanmean(w[m_in])) if m_in.any() else math.nan for w in c]
        to = [float(np.nanmean(w[m_out])) if m_out.any() else math.nan for w in c]
        out.append({"info": info, "which": which, "top_inner": ti, "top_outer": to})
    return out


def contact_class_series(case_dir: Any, *, start_time: float | None = None
                         ) -> dict[str, np.ndarray]:
    """Box-wide q/p of the contact classes of :func:`postprocess.measure.contact_class_stress`
    for every frame from ``start_time`` on: ``{"t", "large", "small", "small_small"}``
    (arrays over frames), for the 2D chute study's comparison of the phases."""
    from postprocess.measure import contact_class_stress
    from postprocess.reader import iter_frames, read_case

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
    from postprocess.measure import contact_counts
    from postprocess.reader import iter_frames, read_case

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


def campaign_claims(*, shear: Sequence[Mapping[str, Any]] = (),
                    chutes: Sequence[Mapping[str, Any]] = (),
                    chutes2d: Sequence[Mapping[str, Any]] = (),
                    comparisons: Sequence[Mapping[str, Any]] = (),
                    annular: Sequence[Mapping[str, Any]] = ()) -> list[Claim]:
    """Every claim of the module docstring from one campaign's records, in a fixed order;
    claims without a run of their kind come back ``not resolved`` saying so."""
    profiles = [c for c in (*chutes, *chutes2d) if c["info"].steady is not False] or \
        [*chutes, *chutes2d]
    return [*shear_cell_claims(shear), *chute_claims(chutes), *chute2d_claims(chutes2d),
            *continuum_claims(comparisons), bagnold_claim(profiles),
            *annular_claims(annular), peclet_claim(profiles)]


# --------------------------------------------------------------------------- output
def claims_table(claims: Iterable[Claim]) -> list[list[str]]:
    """Rows ``[source, claim, published, segflow, grains, duration, verdict, reason]``."""
    rows = []
    for c in claims:
        rows.append([c.source, c.claim, c.published.text, c.value_text, c.grains, c.duration,
                     c.verdict, "; ".join(x for x in (c.reason, c.note) if x)])
    return rows


def write_claims(path: Any, claims: Sequence[Claim], provenance: Mapping[str, Any]) -> None:
    """``claims.json``: the rows, a verdict count and the provenance (atomic write)."""
    from segflow.h5io import write_text_atomic
    from segflow.provenance import to_json

    counts = {v: sum(c.verdict == v for c in claims) for v in (AGREES, DISAGREES, UNRESOLVED)}
    doc = {"claims": [c.to_dict() for c in claims], "counts": counts,
           "provenance": dict(provenance)}
    write_text_atomic(path, to_json(doc))
