"""Fenistein & van Hecke 2003 (Nature 425, 256, "Kinematics: wide shear zones in granular
bulk flow"): the split-bottom cell's surface shear band, and the coupled continuum poster's
split-bottom case on the same cell.

The surface azimuthal velocity is fitted with ``omega / Omega = (1 + erf((r - r_c)/W))/2``,
and over several fill heights ``H`` and split radii ``R_s`` the band centre collapses on
``1 - r_c/R_s = (H/R_s)^{5/2}`` while the width grows as ``W ∝ H^{2/3}``, independent of
``R_s`` (Fenistein & van Hecke 2003 and, for the collapse over grain types, Fenistein,
van de Meent & van Hecke 2004, PRL 92, 094301; segflow's sources hold neither text, so the
rows cite the papers' figures of ``r_c`` and ``W`` against ``H``, not an equation number),
for ``H/R_s`` up to about 0.6; deeper beds leave the law (the band closes
under the surface). The paper shows the collapse without an error measure, so the centre and
width bands are segflow's (reasons at each :class:`Spec`).

A record (:func:`postprocess.validation.records.split_bottom_record`) holds the run's
``info``, ``R_s``, ``H``, ``d_mean``, the DEM's surface band ``dem`` (``r_c``, ``r_c_err``,
``W``, ``W_err``: :func:`postprocess.shear_band.surface_band`), the continuum's ``ngf`` (the
same fit of the coupled model's steady flow, or ``None``), ``band_change`` (``value``,
``err``, ``n``: the large-fraction difference inside minus outside the band, change since the
first window) and ``resolve`` (the size that would resolve that change and its cost).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from postprocess.validation import coupled_ngf_poster
from postprocess.validation.core import (
    AGREES,
    UNRESOLVED,
    Claim,
    Spec,
    combine,
    fit_power_law,
    load_specs,
    missing,
    row,
    verdict,
)

SOURCE = "Fenistein & van Hecke 2003"
Run = Mapping[str, Any]
#: the largest H/R_s the centre law holds for (the paper: up to about 0.6)
MAX_H_OVER_RS = 0.6
#: the change of the inside-minus-outside large fraction a row must resolve (two sigma of
#: the measurement below it): the poster module's smallest change worth predicting
MIN_CHANGE = coupled_ngf_poster.MIN_CHANGE

#: the published claims of this module's rows (fenistein_van_hecke_2003.yaml)
CLAIMS = load_specs(__name__, SOURCE)
CENTRE, WIDTH = (
    CLAIMS[k] for k in ("fvh-band-centre", "fvh-band-width"))
NGF_SOURCE = coupled_ngf_poster.SOURCE
NGF_CENTRE = CLAIMS["fvh-ngf-band-centre"]
NGF_WIDTH = CLAIMS["fvh-ngf-band-width"]
INTO_BAND = CLAIMS["poster-large-into-band"]


def _band(rec: Run, which: str) -> Mapping[str, float] | None:
    b = rec.get(which)
    if not isinstance(b, Mapping) or not all(
            isinstance(b.get(k), int | float) and math.isfinite(b[k]) for k in ("r_c", "W")):
        return None
    return b


def centre_claim(runs: Sequence[Run]) -> Claim:
    """The centre law, every run inside the law's range combined (module docstring)."""
    vals, errs, used, notes, outside = [], [], [], [], []
    for r in runs:
        b = _band(r, "dem")
        if b is None:
            continue
        h = float(r["H"]) / float(r["R_s"])
        if h > MAX_H_OVER_RS:
            outside.append(f"{r['info'].case} (H/R_s = {h:.2f})")
            continue
        law = h ** 2.5
        vals.append((1.0 - b["r_c"] / r["R_s"]) / law)
        errs.append(float(b.get("r_c_err", math.nan)) / r["R_s"] / law)
        used.append(r["info"])
        notes.append(f"{r['info'].case}: H/R_s = {h:.3g}, 1 − r_c/R_s = "
                     f"{1.0 - b['r_c'] / r['R_s']:.3g} against {law:.3g}")
    if not used:
        return row(CENTRE, math.nan, math.nan, [r["info"] for r in runs], unresolved=True,
                   reason="no run with H/R_s ≤ 0.6 and a fitted surface band"
                   + (f"; beyond the law's range: {', '.join(outside)}" if outside else ""))
    v, e, note = combine(vals, errs)
    if not math.isfinite(v):  # one window each: no error
        v, e = float(sum(vals) / len(vals)), math.nan
    skipped = [f"left out, beyond H/R_s = 0.6: {', '.join(outside)}"] if outside else []
    return row(CENTRE, v, e, used, note="; ".join([note, *notes, *skipped]))


def width_claim(runs: Sequence[Run]) -> Claim:
    """``W ∝ H^n``: the exponent over the campaign's heights (two or more)."""
    pts = [(float(r["H"]), b["W"], float(b.get("W_err", math.nan)), r["info"])
           for r in runs if (b := _band(r, "dem")) is not None]
    heights = sorted({p[0] for p in pts})
    if len(heights) < 2:
        return row(WIDTH, math.nan, math.nan, [p[3] for p in pts], unresolved=True,
                   reason=f"{len(heights)} fill height(s) in the campaign: an exponent needs "
                          "two or more")
    errs = [e if math.isfinite(e) and e > 0 else None for _, _, e, _ in pts]
    y_err = None if any(e is None for e in errs) else errs
    n, n_err, _, _ = fit_power_law([p[0] for p in pts], [p[1] for p in pts], y_err)
    note = ", ".join(f"H = {h:.3g}: W = {w:.3g}" for h, w, _, _ in pts)
    return row(WIDTH, n, n_err, [p[3] for p in pts], note=f"{len(heights)} heights; {note}")


def ngf_claims(runs: Sequence[Run]) -> list[Claim]:
    """The coupled model's surface band against the DEM's, centre and width."""
    cen, wid, used, notes = [], [], [], []
    for r in runs:
        b, m = _band(r, "dem"), _band(r, "ngf")
        if b is None or m is None:
            continue
        d = float(r["d_mean"])
        e_c = math.hypot(float(b.get("r_c_err", math.nan)), float(m.get("r_c_err", 0.0)))
        cen.append(((m["r_c"] - b["r_c"]) / d, e_c / d))
        rel = math.hypot(float(b.get("W_err", math.nan)) / b["W"],
                         float(m.get("W_err", 0.0)) / m["W"])
        wid.append((m["W"] / b["W"], m["W"] / b["W"] * rel))
        used.append(r["info"])
        notes.append(f"{r['info'].case}: r_c {m['r_c']:.3g} (NGF) against {b['r_c']:.3g} "
                     f"(DEM), W {m['W']:.3g} against {b['W']:.3g}")
    if not used:
        why = [f"{r['info'].case}: {r.get('ngf_why') or r.get('dem_why') or 'no band'}"
               for r in runs]
        return [row(spec, math.nan, math.nan, [r["info"] for r in runs], unresolved=True,
                    reason="no run with both a DEM and a continuum surface band ("
                    + "; ".join(why) + ")") for spec in (NGF_CENTRE, NGF_WIDTH)]
    own = [r["info"].case for r in runs if r.get("slip_from") is None]
    why = (("the model's wall slip is fitted on the first layer of " + ", ".join(own)
            if own else "the model's wall slip is fitted on the other heights' first layers")
           + "; its μ(I) and A are the campaign's calibration, the band is not fitted")
    out = []
    for spec, pairs in ((NGF_CENTRE, cen), (NGF_WIDTH, wid)):
        v, e, note = combine([p[0] for p in pairs], [p[1] for p in pairs])
        if not math.isfinite(v):
            v, e = float(sum(p[0] for p in pairs) / len(pairs)), math.nan
        out.append(row(spec, v, e, used, note="; ".join([note, *notes, why])))
    return out


def into_band_claims(runs: Sequence[Run]) -> list[Claim]:
    """One row per run: the large fraction inside minus outside the band, change since the
    first window; ``not resolved`` with the size (and cost) that would resolve it."""
    out = []
    for r in runs:
        ch = r.get("band_change") or {}
        v, e = float(ch.get("value", math.nan)), float(ch.get("err", math.nan))
        spec = Spec(f"{INTO_BAND.id}-{r['info'].case}", INTO_BAND.source,
                    f"{INTO_BAND.claim} ({r['info'].case})", INTO_BAND.quantity,
                    INTO_BAND.published, INTO_BAND.estimator)
        verdict_is, _ = verdict(INTO_BAND.published, v, e, steady=r["info"].steady)
        reason = ""
        res = r.get("resolve") or {}
        if verdict_is == UNRESOLVED and res.get("core_hours") is not None:
            reason = (f"resolving a change of {MIN_CHANGE:g} (2σ) needs about "
                      f"{res['grains']:,} grains (lengths ×{res['scale']:.2g}), "
                      f"~{res['core_hours']:.3g} core-hours (segflow.cost)")
        out.append(row(spec, v, e, [r["info"]],
                       note=f"{int(ch.get('n', 0))} windows against the first",
                       reason=reason if verdict_is != AGREES else ""))
    return out


def split_bottom_claims(runs: Sequence[Run]) -> list[Claim]:
    """Every row of this module from the campaign's split-bottom records."""
    if not runs:
        return [missing(CENTRE, "split-bottom cell"), missing(WIDTH, "split-bottom cell"),
                missing(NGF_CENTRE, "split-bottom cell"), missing(NGF_WIDTH, "split-bottom cell"),
                missing(INTO_BAND, "split-bottom cell")]
    return [centre_claim(runs), width_claim(runs), *ngf_claims(runs), *into_band_claims(runs)]


__all__ = ["CENTRE", "INTO_BAND", "NGF_CENTRE", "NGF_WIDTH", "SOURCE", "WIDTH",
           "centre_claim", "into_band_claims", "ngf_claims", "split_bottom_claims",
           "width_claim"]
