"""The verdicts the tiny campaign's reduced runs must reach, and its report's prediction figures.

Each expectation follows from what the row computes and from the size and length of the tiny
runs (tests/workflow/tiny.yaml), not from a copy of one run's output: the comment on each says
why. A change that moves one of them (a verdict the physics at this size does not allow, or
one reached for another reason) fails here with the row's id.
"""

import json
import math
import re

from postprocess import validation as V

U, A, FIT, NC = V.UNRESOLVED, V.AGREES, V.FIT, V.NOT_COMPARABLE

# (verdict, a phrase of the reason that must be why)
EXPECTED = {
    # The shear runs last 8 strains with one thermo row a time unit (8 rows): the steady test
    # (postprocess.steady) asks for a window of at least 10 correlation times, which 8 rows
    # cannot hold, so every shear row that needs a steady state is not resolved by that.
    "bj-kappa": (U, "run not steady"),
    "bj-Dz": (U, "run not steady"),
    "bj-Dy": (U, "run not steady"),
    "bj-pressure": (U, "run not steady"),
    # The sweep has one rising fraction (the preset's 0.5), one buoyancy (2.0) at both solid
    # fractions, and two solid fractions at one shear rate: I spans a factor of a few, never
    # the decade the drag exponent is claimed over.
    "bj-kappa-rising": (U, "one rising fraction"),
    "bj-linear-B": (U, "two buoyancies"),
    "bj-drag-exponent": (U, "less than the decade"),
    # One layered 3D chute, 8 d deep, 24 sqrt(d/g) long: large grains rising at a percolation
    # speed of order 0.01-0.1 sqrt(gd) need H/w_p ~ 10^2-10^3 sqrt(d/g) to invert, so alpha is
    # still rising at the end (not steady) and the inversion is not resolved; slope and
    # friction trends need two layered chutes that differ in one of them.
    "chute-inverts": (U, "run not steady"),
    "chute-slope": (U, "no two layered chutes"),
    "chute-friction": (U, "no two layered chutes"),
    # Contacts over the whole run (not gated): a large grain (size ratio 1.5) has more surface
    # for neighbours than a small one, and the small grains that sink most are those that
    # fall through voids with few contacts; the gap is several contacts, many sigma.
    "chute-contacts": (A, ""),
    # Two 2D chutes, one slope: the per-run mu_s estimator needs three slopes per fraction.
    "chute2d-mu_s": (U, "3 slopes"),
    # The continuum's calibration runs (calibration_chute, calibration_chute_2d and the
    # annular cell, whose coupled model starts from its own DEM) are fits, never agreement.
    "continuum-chute": (FIT, "fitted on this run"),
    "continuum-chute2d/large~0.3_small~0.7": (FIT, "fitted on this run"),
    "continuum-annular": (FIT, "fitted on this run"),
    # The out-of-sample 2D chute starts mixed (c = 0.5) in a 10 d bed for 16 sqrt(d/g): the
    # large grains move a fraction of a diameter, the profile changes by less than the 0.05
    # rms the row needs to judge a prediction, so there is nothing to predict at this size.
    "continuum-chute2d/large~0.5_small~0.5": (U, "barely segregated"),
    # No chute is steady (the layered 3D bed is still inverting; a chute started from rest
    # accelerates over tens of sqrt(d/g), longer than the 16-24 of the tiny runs), so the
    # Bagnold exponent of every chute is gated; the annular run (6 sqrt(d/g)) is not steady.
    "poster-bagnold": (U, "run not steady"),
    "annular-inner-top-DEM": (U, "run not steady"),
    # the annular continuum's C_sr and wall slip are fitted on the annular run itself (the
    # campaign has no other rotating run to predict it from): a fit
    "annular-inner-top-continuum": (FIT, "fitted on this run"),
    # Pe = qH/D grows with the depth, and the quoted experiments' depth is not in the source:
    # not comparable at any size.
    "gray-peclet": (NC, "grows with the bed depth"),
    # The chute study's onset time is in seconds of its SI grains (μ = 0.4); the tiny chute is
    # the poster's reduced-unit bed (μ = 0.5): no run of that kind.
    "chute-onset": (U, "no run of this kind"),
    # The tiny campaign has no split-bottom cell: its band rows have no run to judge.
    "fvh-band-centre": (U, "no run of this kind"),
    "fvh-band-width": (U, "no run of this kind"),
    "fvh-ngf-band-centre": (U, "no run of this kind"),
    "fvh-ngf-band-width": (U, "no run of this kind"),
    "poster-large-into-band": (U, "no run of this kind"),
}


def _claims(work):
    doc = json.loads((work / "results/validation/claims.json").read_text())
    return {r["id"]: r for r in doc["claims"]}


def test_each_row_reaches_the_verdict_its_runs_allow(tiny_campaign):
    rows = _claims(tiny_campaign)
    assert set(EXPECTED) <= set(rows), sorted(set(EXPECTED) - set(rows))
    for cid, (verdict, why) in EXPECTED.items():
        r = rows[cid]
        assert r["verdict"] == verdict, (cid, r["verdict"], r["reason"])
        assert why in r["reason"], (cid, r["reason"])
    # The 2D q/p rows are measured over the whole run (not gated): the paper's sign (large
    # grains' q/p above the small ones', Φ < 0.7) at two 2D chutes of 10 d is a signal of about
    # two sigma, so "agrees" and "not resolved" are both what this size allows; the opposite
    # sign beyond two sigma is not.
    for cid in ("chute2d-qp", "chute2d-qp-contacts"):
        r = rows[cid]
        assert r["verdict"] in (A, U), (cid, r["verdict"], r["reason"])
        assert math.isfinite(r["value"]) and r["value"] > 0, (cid, r["value_text"])
    # every chute and the annular cell are not steady, as the expectations above assume
    # (None: a row that does not assess steadiness)
    for cid in ("chute", "chute2d/large~0.3_small~0.7", "chute2d/large~0.5_small~0.5",
                "annular"):
        seen = {run["steady"] for r in rows.values() for run in r["runs"] if run["case"] == cid}
        assert False in seen and True not in seen, (cid, seen)
    # no row agrees on data it was fitted on: a continuum row is a fit exactly where its
    # comparison record says the run was a calibration run
    for r in rows.values():
        if r["id"].startswith("continuum-"):
            cid = r["id"].removeprefix("continuum-")
            rec = json.loads((tiny_campaign / "results/comparison" / f"{cid}.json").read_text())
            assert (r["verdict"] == FIT) == (rec["role"] == "calibration"), (cid, rec["role"])


def test_report_shows_each_chute_comparison_in_its_own_section(tiny_campaign):
    """One figure per chute comparison (DEM with its error, the continuum band, the baseline):
    the out-of-sample 2D chute's among the predictions, the calibration chutes' among the fits;
    the "Read this first" list names the rows on segflow's own band."""
    html = (tiny_campaign / "results/report/report.html").read_text()
    preds = html[html.index('<section id="predictions">'):html.index('<section id="fits">')]
    fits = html[html.index('<section id="fits">'):html.index('<section id="calibration">')]
    assert re.search(r'alt="Prediction: chute2d/large~0\.5_small~0\.5"', preds)
    for cid in ("chute", "chute2d/large~0.3_small~0.7"):
        assert f'alt="Calibration fit: {cid}"' in fits and f'alt="Calibration fit: {cid}"' \
            not in preds, cid
    assert "Prediction:" not in fits
    for cid in ("chute", "chute2d/large~0.3_small~0.7", "chute2d/large~0.5_small~0.5"):
        idx = json.loads((tiny_campaign / "results/report/predictions" / cid
                          / "figures.json").read_text())
        rec = json.loads((tiny_campaign / "results/comparison" / f"{cid}.json").read_text())
        (fig,) = idx
        assert fig["role"] == rec["role"] and fig["case"] == cid
        # the caption quotes the comparison record's numbers
        assert f"rms_c = {rec['rms_c']:.3g}" in fig["caption"], fig["caption"]
        assert f"ratio {rec['ratio']:.3g}" in fig["caption"], fig["caption"]
        assert fig["beats_baseline_twofold"] == (rec["ratio"] < 0.5)
    caveats = html[html.index('<section id="caveats">'):html.index('<section id="validation">')]
    for r in _claims(tiny_campaign).values():
        if r["published"]["tolerance"] == V.SEGFLOW and r["verdict"] != FIT:
            assert f"<li>{r['id']}: " in caveats.replace("&#x27;", "'"), r["id"]
