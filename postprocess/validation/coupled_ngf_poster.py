"""The poster "A three-dimensional continuum model for coupled size segregation and flow in
bidisperse granular mixtures" (coupled segregation + nonlocal granular fluidity): the
continuum against the DEM (the flux law on a given flow; the NGF flow against the DEM's; the
coupled model with its flow predicted), the Bagnold profile of its inclined plane, and the
annular cell.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from postprocess.validation.core import (
    AGREES,
    FIT,
    NOT_COMPARABLE,
    Claim,
    Spec,
    combine,
    fit_bagnold_exponent,
    load_specs,
    missing,
    row,
)

SOURCE = ("A three-dimensional continuum model for coupled size segregation and flow in "
          "bidisperse granular mixtures")
SHORT = "“3D continuum model for coupled size segregation and flow” (poster)"
Run = Mapping[str, Any]
#: a DEM that changed by less than this rms from its first window has nothing to predict
MIN_CHANGE = 0.05

#: the published claims of this module's rows (coupled_ngf_poster.yaml)
CLAIMS = load_specs(__name__, SOURCE)
CONTINUUM, BAGNOLD, FLOW, COUPLED, ANNULAR = (
    CLAIMS[k] for k in ("continuum-profiles", "poster-bagnold", "ngf-flow", "coupled-ngf",
        "annular-inner-top"))


def _is_fit(c: Run) -> bool:
    case = c["info"].case
    return c.get("role") == "calibration" or case in (c.get("fitted_on") or ())


def _finite(x: Any) -> bool:
    return x is not None and math.isfinite(float(x))


def _ratio(c: Run) -> tuple[float, float, float, str]:
    """``(ratio, error, baseline, note)`` of a comparison record. The comparison's own
    ``ratio`` / ``ratio_err`` (against its ``baseline_rms``) when it gives them; otherwise
    rms_c over ``rms_c_static`` with the prediction's band on rms_c (``rms_c_band``, ``band``
    or ``err``) and the baseline's error (``rms_c_static_err``) in quadrature."""
    base = float(c["baseline_rms"] if _finite(c.get("baseline_rms")) else c["rms_c_static"])
    ratio = float(c["ratio"]) if _finite(c.get("ratio")) else \
        (float(c["rms_c"]) / base if base > 0 else math.nan)
    if _finite(c.get("ratio_err")):
        return ratio, float(c["ratio_err"]), base, ""
    band = next((c[k] for k in ("rms_c_band", "band", "err") if _finite(c.get(k))), None)
    if band is None:
        return ratio, 0.0, base, "no prediction band: the row carries no parameter uncertainty"
    rel_c = float(band) / float(c["rms_c"]) if c["rms_c"] > 0 else 0.0
    rel_b = float(c.get("rms_c_static_err") or 0.0) / base if base > 0 else 0.0
    return ratio, abs(ratio) * math.hypot(rel_c, rel_b), base, ""


def continuum_claims(comparisons: Sequence[Run]) -> list[Claim]:
    """One row per compared case: calibration runs as fits, the others as predictions.

    Record: ``info``, ``rms_c``, ``rms_c_static``; optional ``role`` (``calibration`` /
    ``prediction``), ``fitted_on`` (case ids), ``ratio`` / ``ratio_err`` / ``baseline_rms``
    (the comparison's own), ``rms_c_band`` / ``band`` / ``err`` (the band on rms_c),
    ``rms_c_static_err``. A run the model was fitted on is a :data:`FIT`, never agreement.
    A chute's record may add ``flow_model`` (the flow the flux law was given: its row is
    named for it), ``velocity_err_steady`` ± ``velocity_err_steady_err``,
    ``velocity_inside_band``, ``slip_d`` (the NGF flow row, :data:`FLOW`) and
    ``coupled_ngf`` (the coupled model's ``rms_c``, ``ratio``, ``ratio_err``,
    ``baseline_rms``: its row, :data:`COUPLED`, judged only where the flow row agrees),
    ``material`` and ``calibration_material`` (the run's contact law and those of the grains
    the μ(I) was calibrated on: a flow of other grains is :data:`NOT_COMPARABLE`).
    """
    if not comparisons:
        return [missing(CONTINUUM, "compared case")]
    out = []
    for c in comparisons:
        case = c["info"].case
        ratio, err, base, no_band = _ratio(c)
        claim = CONTINUUM.claim
        if c.get("flow_model"):   # a chute: the flux law on a flow it was given
            given = ("the calibration chutes' DEM flow" if c["flow_model"] == "calibration chutes"
                     else f"the {c['flow_model']}")
            claim = f"DEM concentration profiles follow the 1D flux law on {given}"
        spec = Spec(f"continuum-{case}", SOURCE, f"{claim} ({case})",
                    CONTINUUM.quantity, CONTINUUM.published, CONTINUUM.estimator)
        note = f"rms_c = {c['rms_c']:.3g}, no-segregation baseline {base:.3g}"
        if c.get("fitted_on"):
            note += f"; fitted on {', '.join(c['fitted_on'])}"
        if _is_fit(c):
            out.append(row(spec, ratio, err, [c["info"]], note=note, verdict_as=FIT,
                           reason="the continuum was fitted on this run: a calibration fit, "
                                  "not a test"))
            if _finite(c.get("velocity_err_steady")):
                out.extend(_flow_and_coupled(c))
            continue
        small = base < MIN_CHANGE
        out.append(row(spec, ratio, err, [c["info"]],
                       note="; ".join(x for x in (note, no_band) if x), unresolved=small,
                       reason=f"the DEM barely segregated (rms change {base:.3g} < "
                              f"{MIN_CHANGE:g}): nothing to predict" if small else
                              "the continuum does not beat the no-segregation baseline "
                              "twofold"))
        if _finite(c.get("velocity_err_steady")):
            out.extend(_flow_and_coupled(c))
    return out


def _flow_and_coupled(c: Run) -> list[Claim]:
    """The NGF flow row of a chute comparison and, where the prediction has it, the coupled
    model's row: a fit on a calibration run; on a judged run the coupled row is judged only
    when the flow row agrees, else it says by how much the flow missed."""
    case = c["info"].case
    fit = _is_fit(c)
    v, e = float(c["velocity_err_steady"]), float(c.get("velocity_err_steady_err") or 0.0)
    note = (f"velocity error {v:.3g} of the surface speed, "
            f"{float(c.get('velocity_inside_band', math.nan)):.0%} of the bins inside the "
            f"DEM's window band; base slip {float(c.get('slip_d', math.nan)):.3g} d̄")
    spec = Spec(f"{FLOW.id}-{case}", SOURCE, f"{FLOW.claim} ({case})", FLOW.quantity,
                FLOW.published, FLOW.estimator)
    other = _other_grains(c)
    if fit:
        flow_row = row(spec, v, e, [c["info"]], note=note, verdict_as=FIT,
                       reason="μ(I) and the base slip were fitted on this run: a calibration "
                              "fit, not a test")
    elif other:
        flow_row = row(spec, v, e, [c["info"]], note=note, verdict_as=NOT_COMPARABLE,
                       reason=other)
    else:
        flow_row = row(spec, v, e, [c["info"]], note=note,
                       reason="the NGF flow with segflow's calibrated rheology misses the DEM's")
    out = [flow_row]
    cp = c.get("coupled_ngf")
    if isinstance(cp, Mapping) and _finite(cp.get("rms_c")):
        rec = dict(cp) | {"info": c["info"], "role": c.get("role"),
                          "fitted_on": c.get("fitted_on")}
        ratio, err, base, _ = _ratio(rec)
        cspec = Spec(f"{COUPLED.id}-{case}", SOURCE, f"{COUPLED.claim} ({case})",
                     COUPLED.quantity, COUPLED.published, COUPLED.estimator)
        cnote = f"rms_c = {float(cp['rms_c']):.3g}, no-segregation baseline {base:.3g}"
        if fit:
            out.append(row(cspec, ratio, err, [c["info"]], note=cnote, verdict_as=FIT,
                           reason="the parameters were fitted on this run: a calibration fit"))
        elif other:
            out.append(row(cspec, ratio, err, [c["info"]], note=cnote,
                           verdict_as=NOT_COMPARABLE, reason=other))
        elif flow_row.verdict != AGREES:
            out.append(row(cspec, ratio, err, [c["info"]], note=cnote, unresolved=True,
                           reason=f"flow not matched: velocity error {v:.3g} of the surface "
                                  "speed"))
        else:
            out.append(row(cspec, ratio, err, [c["info"]], note=cnote,
                           unresolved=base < MIN_CHANGE,
                           reason=f"the DEM barely segregated (rms change {base:.3g} < "
                                  f"{MIN_CHANGE:g})" if base < MIN_CHANGE else
                                  "the coupled model does not beat the no-segregation "
                                  "baseline twofold"))
    return out


def _other_grains(c: Run) -> str:
    """Why a run's flow is not comparable with the NGF flow: its grains are not those its
    μ(I) was calibrated on (μ(I) is a material's: the poster calibrates it on the grains it
    predicts); "" when they are, or when the record does not say."""
    mat, cal = c.get("material"), c.get("calibration_material")
    if not mat or not cal or list(mat) in [list(m) for m in cal]:
        return ""
    return (f"μ(I) was calibrated on other grains (contact {tuple(cal[0])}), this run's are "
            f"{tuple(mat)}: a calibration set of these grains would make it a test")


def bagnold_claim(chutes: Sequence[Run]) -> Claim:
    """Every chute with a velocity profile, the exponents combined (no best-of-N).

    Record: ``info``, ``zeta`` (height above the base / flow depth), ``v`` (steady mean
    downslope velocity), ``H`` and ``d_mean`` (the bed the row names)."""
    fits, used, beds = [], [], []
    for c in chutes:
        try:
            n, ne = fit_bagnold_exponent(c["zeta"], c["v"])
        except (ValueError, RuntimeError):
            continue
        fits.append((n, max(ne, 1e-9)))
        used.append(c["info"])
        if c.get("H") and c.get("d_mean"):
            beds.append(f"{c['info'].case}: H = {c['H'] / c['d_mean']:.3g} d̄")
    if not fits:
        return missing(BAGNOLD, "chute with a velocity profile")
    n, ne, note = combine([f for f, _ in fits], [e for _, e in fits])
    return row(BAGNOLD, n, ne, used, note="; ".join([note, *beds]),
               reason="the poster's plane is H = 50 d̄; a thinner bed's base layer and free "
                      "surface take a larger share of the depth")


def _change(ti: Sequence[float], to: Sequence[float], first: int, *, noisy: bool = True
            ) -> tuple[float, float, int]:
    """``(mean of the difference over windows first.. minus the first window's, error, n)``;
    the error adds the window scatter as the first window's own noise. A deterministic
    series (``noisy=False``: the continuum) has no error; a noisy one with a single window
    has no error estimate (``nan``)."""
    d = np.asarray(ti, float) - np.asarray(to, float)
    ref, tail = d[0], d[max(int(first), 1):]
    tail = tail[np.isfinite(tail)]
    if not math.isfinite(ref) or tail.size == 0:
        return math.nan, math.nan, 0
    if tail.size == 1 or not noisy:
        return float(tail.mean() - ref), (math.nan if noisy else 0.0), int(tail.size)
    s = float(tail.std(ddof=1))
    return float(tail.mean() - ref), math.hypot(s / math.sqrt(tail.size), s), int(tail.size)


def annular_claims(runs: Sequence[Run]) -> list[Claim]:
    """The annular cell: the change since the first window, per model (DEM, continuum).

    Record: ``info``, ``which`` (``DEM`` / ``continuum``), ``top_inner``, ``top_outer``
    (per window over the whole run), ``first`` (first steady window) and, for the continuum,
    ``fitted`` (its parameters were fitted on this run: a :data:`FIT`, never agreement; a
    record without it counts as fitted, the coupled model's default)."""
    if not runs:
        return [missing(ANNULAR, "annular cell")]
    out = []
    for r in runs:
        v, e, n = _change(r["top_inner"], r["top_outer"], int(r.get("first", 1)),
                          noisy=r["which"] == "DEM")
        spec = Spec(f"annular-inner-top-{r['which']}", SOURCE,
                    f"{ANNULAR.claim} ({r['which']})", ANNULAR.quantity, ANNULAR.published,
                    ANNULAR.estimator)
        note = f"{n} windows against the first"
        if r["which"] == "continuum" and r.get("fitted", True):
            out.append(row(spec, v, e, [r["info"]], note=note, verdict_as=FIT,
                           reason="the continuum's C_sr and wall slip were fitted on this run: "
                                  "a calibration fit, not a test"))
        else:
            out.append(row(spec, v, e, [r["info"]], note=note))
    return out
