"""The LIGGGHTS chute study: "Discrete element modelling of grain size segregation in
bi-disperse granular flows down chute" (3D DEM, Hertz, d_l/d_s = 2, layered starts).

Records (:func:`~postprocess.validation.records.chute_record`): ``info`` (time in
``sqrt(d/g)``), ``angle``, ``friction``, ``initial`` (``layered``/``mixed``), ``t`` (scaled),
``alpha`` (eq. 5), ``time_unit_s`` (``sqrt(d/g)`` in seconds; SI cases only), ``depth_d``
and ``width_d`` (settled bed depth and cell width in small diameters), and for tracked runs
``contacts_small_sinking``, ``contacts_large_rising`` (mean contacts per tracked grain, arrays
over the tracked grains).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from postprocess.uncertainty import curve_fit, format_value
from postprocess.validation.core import (
    Claim,
    combine,
    fit_line,
    load_specs,
    missing,
    row,
)

SOURCE = ("Discrete element modelling of grain size segregation in bi-disperse granular "
          "flows down chute")
SHORT = "“Grain size segregation … down chute” (LIGGGHTS DEM)"
Run = Mapping[str, Any]
#: the friction coefficients the study varies (table 1, group II: 0.1–0.5)
FRICTION_RANGE = (0.1, 0.5)

#: the published claims of this module's rows (chute_dem_3d.yaml)
CLAIMS = load_specs(__name__, SOURCE)
INVERTS, SLOPE, FRICTION, CONTACTS, ONSET = (
    CLAIMS[k] for k in ("chute-inverts", "chute-slope", "chute-friction", "chute-contacts",
                        "chute-onset"))
SPECS = (INVERTS, SLOPE, FRICTION, CONTACTS, ONSET)
#: the study's sample (section 2 and table 1: 40 x 40 d_s, 22,634 grains settled 21 d_s deep)
#: and the α at which segregation has started (a tenth of the mixed state's 0.5)
STUDY_BED_D, STUDY_WIDTH_D, ONSET_ALPHA = 21.0, 40.0, 0.05


def final_alpha(t: np.ndarray, a: np.ndarray, frac: float = 0.25) -> tuple[float, float]:
    """Mean of the last ``frac`` of a series and its error (4 blocks)."""
    a = np.asarray(a, float)
    tail = a[-max(4, round(frac * a.size)):]
    means = np.array([b.mean() for b in np.array_split(tail, 4) if b.size])
    return float(tail.mean()), float(means.std(ddof=1) / math.sqrt(means.size))


def relaxation_rate(t: np.ndarray, a: np.ndarray) -> tuple[float, float]:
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


def trend(runs: Sequence[Run], key: str, same: str,
          measure: Callable[[Run], tuple[float, float]]) -> tuple[float, float, str, list[Run]]:
    """The change of ``measure`` across the range of ``key`` among runs alike in ``same``:
    per group of equal ``same`` with >= 2 values of ``key``, a weighted line through every
    run's ``measure`` times the group's ``key`` range (two runs: exactly their difference,
    errors in quadrature), then the groups combined. ``(change, err, note, runs used)``."""
    changes, used, notes = [], [], []
    for val in sorted({r[same] for r in runs}):
        grp = sorted((r for r in runs if r[same] == val), key=lambda r: r[key])
        if len({r[key] for r in grp}) < 2:
            continue
        m = [measure(r) for r in grp]
        if not all(math.isfinite(x) and math.isfinite(e) for x, e in m):
            continue
        x = [r[key] for r in grp]
        coef, cov = fit_line(x, [v for v, _ in m], [max(e, 1e-12) for _, e in m])
        span = max(x) - min(x)
        changes.append((float(coef[1]) * span, math.sqrt(cov[1, 1]) * span))
        used += grp
        notes += [f"{key} {r[key]:g}: {format_value(*v)}" for r, v in zip(grp, m, strict=True)]
    if not changes:
        return math.nan, math.nan, "", used
    v, e, note = combine([c for c, _ in changes], [max(s, 1e-12) for _, s in changes])
    return v, e, "; ".join([note, *notes]), used


def inverts_claim(layered: Sequence[Run]) -> Claim:
    """Every layered run's final α, combined (no best-of-N)."""
    finals = [final_alpha(c["t"], c["alpha"]) for c in layered]
    v, e, note = combine([f for f, _ in finals], [s for _, s in finals])
    each = "; ".join(f"{c['info'].case}: α_end = {format_value(*f)}"
                     for c, f in zip(layered, finals, strict=True))
    return row(INVERTS, v, e, [c["info"] for c in layered], note=f"{note}; {each}")


def slope_claim(layered: Sequence[Run]) -> Claim:
    """The rise rate of α(t) across the slopes at each friction, every run entering; over
    the whole run (not gated on a steady state: the paper compares the rise, § 3.1)."""
    v, e, note, used = trend(layered, "angle", "friction",
                             lambda c: relaxation_rate(c["t"], c["alpha"]))
    if not used:
        return row(SLOPE, math.nan, math.nan, [c["info"] for c in layered], unresolved=True,
                   reason="no two layered chutes at the same friction and different slopes")
    return row(SLOPE, v, e, [c["info"] for c in used], gated=False,
               note=f"{note} (1/τ per √(d/g))")


def friction_claim(layered: Sequence[Run]) -> Claim:
    """Final α across the frictions at each slope, only the runs inside the study's friction
    range (table 1, group II), every one of them entering."""
    lo_mu, hi_mu = FRICTION_RANGE
    inside = [c for c in layered if lo_mu <= c["friction"] <= hi_mu]
    out = [c["info"].case for c in layered if c not in inside]
    left = (f"{len(out)} run(s) outside the study's μ = {lo_mu:g}–{hi_mu:g} left out "
            f"({', '.join(out)})" if out else "")
    v, e, note, used = trend(inside, "friction", "angle",
                             lambda c: final_alpha(c["t"], c["alpha"]))
    if not used:
        why = "no two layered chutes at the same slope and different frictions inside " \
              f"μ = {lo_mu:g}–{hi_mu:g}"
        return row(FRICTION, math.nan, math.nan, [c["info"] for c in layered],
                   unresolved=True, reason=f"{why}; {left}" if left else why)
    return row(FRICTION, v, e, [c["info"] for c in used],
               note=f"{note}; {left}" if left else note)


def contacts_claim(layered: Sequence[Run]) -> Claim:
    """Every tracked run's contact difference, combined; over the whole run (not gated)."""
    tracked = [c for c in layered if c.get("contacts_small_sinking") is not None]
    if not tracked:
        return missing(CONTACTS, "tracked grains of a layered 3D chute")
    diffs, notes = [], []
    for c in tracked:
        s = np.asarray(c["contacts_small_sinking"], float)
        lg = np.asarray(c["contacts_large_rising"], float)
        if s.size < 2 or lg.size < 2:
            continue
        e = math.hypot(lg.std(ddof=1) / math.sqrt(lg.size), s.std(ddof=1) / math.sqrt(s.size))
        diffs.append((float(lg.mean() - s.mean()), e))
        notes.append(f"{c['info'].case}: {lg.size} large, {s.size} small tracked, "
                     f"{lg.mean():.2f} vs {s.mean():.2f} contacts")
    v, e, note = combine([d for d, _ in diffs], [s for _, s in diffs])
    return row(CONTACTS, v, e, [c["info"] for c in tracked], gated=False,
               note="; ".join([note, *notes]))


def onset_time(t: np.ndarray, a: np.ndarray, level: float = ONSET_ALPHA) -> tuple[float, float]:
    """``(t, err)`` at which ``a`` first reaches ``level`` (linear between samples; error the
    sample spacing over √12); NaN when it never does."""
    t, a = np.asarray(t, float), np.asarray(a, float)
    hit = np.flatnonzero(np.isfinite(a) & (a >= level))
    if hit.size == 0 or t.size < 2:
        return math.nan, math.nan
    i = int(hit[0])
    if i == 0:
        return float(t[0]), float(t[1] - t[0]) / math.sqrt(12.0)
    t_on = t[i - 1] + (level - a[i - 1]) / (a[i] - a[i - 1]) * (t[i] - t[i - 1])
    return float(t_on), float(t[i] - t[i - 1]) / math.sqrt(12.0)


def onset_claim(layered: Sequence[Run]) -> Claim:
    """The delay before segregation starts (group I: μ = 0.4), in seconds, every such run
    entering; judged only on beds of the study's sample size, since the study attributes the
    delay to the rearrangement and dilation of the sample as a whole (§ 3.1)."""
    runs = [c for c in layered if math.isclose(c["friction"], 0.4)
            and c.get("time_unit_s") is not None]
    if not runs:
        return missing(ONSET, "layered 3D chute at μ = 0.4 in SI units")
    on = [onset_time(np.asarray(c["t"], float) * c["time_unit_s"], c["alpha"]) for c in runs]
    ok = [(c, o) for c, o in zip(runs, on, strict=True) if math.isfinite(o[0])]
    if not ok:
        return row(ONSET, math.nan, math.nan, [c["info"] for c in runs], unresolved=True,
                   reason=f"α(t) never reaches {ONSET_ALPHA:g} in these runs")
    v, e, note = combine([o[0] for _, o in ok], [max(o[1], 1e-9) for _, o in ok])
    beds = sorted({(round(c["depth_d"], 1), round(c["width_d"], 1)) for c, _ in ok})
    small = [b for b in beds if b[0] < 0.9 * STUDY_BED_D or b[1] < 0.9 * STUDY_WIDTH_D]
    each = "; ".join(f"{c['info'].case}: {format_value(*o)} s" for c, o in ok)
    if small:
        sizes = ", ".join(f"{d:g} d_s deep, {w:g} d_s wide" for d, w in small)
        return row(ONSET, v, e, [c["info"] for c, _ in ok], gated=False, unresolved=True,
                   note=f"{note}; {each}",
                   reason=f"the study's delay is the rearrangement and dilation of its "
                          f"{STUDY_WIDTH_D:g} × {STUDY_WIDTH_D:g} d_s sample, "
                          f"{STUDY_BED_D:g} d_s deep (§ 3.1); these beds are {sizes}")
    return row(ONSET, v, e, [c["info"] for c, _ in ok], gated=False, note=f"{note}; {each}")


def chute_claims(chutes: Sequence[Run]) -> list[Claim]:
    """Every row of the study from the campaign's layered 3D chutes."""
    layered = [c for c in chutes if c.get("initial") == "layered"]
    if not layered:
        return [missing(s, "3D chute from a layered start") for s in SPECS]
    return [inverts_claim(layered), slope_claim(layered), friction_claim(layered),
            contacts_claim(layered), onset_claim(layered)]
