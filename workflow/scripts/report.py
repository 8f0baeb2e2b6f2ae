"""Self-contained HTML report: figures embedded as base64 PNG, a page (section) per case."""

import base64
import html
import json
import sys
from pathlib import Path

import yaml

from postprocess.uncertainty import format_value
from segflow.h5io import write_text_atomic

sys.stderr = open(snakemake.log[0], "w")
P = snakemake.params
cal = yaml.safe_load(Path(snakemake.input.calibration).read_text())
esc = html.escape


def figures(folder):
    idx = json.loads((Path(folder) / "figures.json").read_text())
    parts = []
    for fig in idx:
        data = base64.b64encode((Path(folder) / fig["file"]).read_bytes()).decode()
        prov = "; ".join(f"{esc(Path(k).name)}: {esc(str(v))}" for k, v in fig["provenance"].items())
        parts.append(
            f'<figure><img alt="{esc(fig["title"])}" src="data:image/png;base64,{data}">'
            f"<figcaption><b>{esc(fig['title'])}.</b> {esc(fig['caption'])}"
            f'<div class="prov">provenance: {prov}</div></figcaption></figure>')
    return "\n".join(parts)


def table(header, rows):
    th = "".join(f"<th>{esc(str(h))}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{esc(str(c))}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><tr>{th}</tr>{body}</table>"


def fmt(value, err=None):
    """A value to its significant digits; a parameter without an error is marked fixed."""
    if not isinstance(value, float | int):
        return str(value)
    return format_value(float(value), err, fixed="fixed")


keys = ["kappa", "D_a", "D_b", "S_r", "mu_s", "mu_2", "I_0", "A"]
c, p = cal["calibrated"], cal["paper"]
cal_rows = [[k, fmt(c[k], c.get(k + "_err")), format_value(p[k], p.get(k + "_err"), fixed=""),
             cal["notes"].get(k if k in cal["notes"] else {"D_a": "D_z", "D_b": "D_z", "mu_s": "mu_I",
                              "mu_2": "mu_I", "I_0": "mu_I"}.get(k, k), "")] for k in keys]
lines = Path(snakemake.input.comparison).read_text().strip().splitlines()
cmp_rows = [ln.split("\t") for ln in lines[1:]]
cmp_head = lines[0].split("\t")
claims = json.loads(Path(snakemake.input.claims).read_text())
VERDICT_CLASS = {"agrees": "ok", "disagrees": "bad", "not resolved at this size": "open",
                 "not comparable as it stands": "open", "calibration fit": "fit"}
HEAD = ["source", "claim", "published", "band from", "segflow", "grains", "duration", "verdict",
        "why"]
FIT = "calibration fit"


def claim_rows(rows):
    """Table rows of claims.json rows: the source's short name, the band's source, the
    verdict as the validation code words it (segflow's own band named)."""
    body = []
    for cl in rows:
        pub = cl["published"]
        band = pub.get("tolerance", "") + (f" ({pub['cite']})" if pub.get("cite") else "")
        cells = [cl["claim"], pub["text"], band, cl["value_text"], cl["grains"], cl["duration"]]
        short = cl.get("source_short", cl["source"])
        tds = f'<td title="{esc(cl["source"])}">{esc(short)}</td>'
        tds += "".join(f"<td>{esc(str(x))}</td>" for x in cells)
        tds += (f'<td class="{VERDICT_CLASS.get(cl["verdict"], "")}">'
                f'{esc(cl.get("verdict_text", cl["verdict"]))}</td>')
        tds += f'<td>{esc("; ".join(x for x in (cl["reason"], cl["note"]) if x))}</td>'
        body.append(f'<tr id="claim-{esc(cl["id"])}">{tds}</tr>')
    th = "".join(f"<th>{esc(h)}</th>" for h in HEAD)
    return f'<table class="claims"><tr>{th}</tr>{"".join(body)}</table>'


def is_prediction(cl):
    """A continuum row judged on a run it was not fitted on."""
    return cl["verdict"] != FIT and (cl["id"].startswith("continuum-")
                                     or cl["id"].endswith("-continuum"))


def validation_section():
    """The papers' claims, the continuum's out-of-sample predictions and its calibration fits,
    each in its own section: a row fitted on its own run is never counted as agreement."""
    tests = [c for c in claims["claims"] if c["verdict"] != FIT and not is_prediction(c)]
    preds = [c for c in claims["claims"] if is_prediction(c)]
    fits = [c for c in claims["claims"] if c["verdict"] == FIT]
    n = claims["counts"]
    counts = ", ".join(f"{v} {esc(k)}" for k, v in n.items() if v)
    out = (f'<section id="validation"><h2>Validation against the source papers</h2>'
           f"<p>All rows: {counts}. A value agrees when it lies within 2 sigma of the "
           "published value (errors combined), disagrees beyond that, and is not resolved "
           "when its error bar is wider than the published band, a run behind it is not "
           "steady, or the campaign has no run of its kind; a row is not comparable when the "
           "paper measured on a set-up whose difference decides the number. The column "
           "<i>band from</i> says whether the band is the paper's stated error, the scatter "
           "of the paper's data, a bound, or segflow's own choice (then the verdict says so). "
           "Durations are in t/√(d/g) (gravity-driven cells) or shear strains γ̇t; "
           "paper-scale runs for the unresolved claims: <code>config/paper.yaml</code>. "
           "Per-run records: <code>results/validation/records.json</code>.</p>"
           f"{claim_rows(tests)}</section>")
    out += ('<section id="predictions"><h2>Out-of-sample predictions of the continuum</h2>'
            "<p>Runs the continuum was not fitted on; a prediction's error is its band.</p>"
            f"{claim_rows(preds)}</section>")
    if fits:
        out += ('<section id="fits"><h2>Calibration fits (not tests)</h2><p>The continuum '
                "was fitted on these runs; how well the fit reproduces them says nothing of "
                "its predictive power, so they are not counted as agreement.</p>"
                f"{claim_rows(fits)}</section>")
    return out


def caveats():
    """Plain statements: rows on segflow's own tolerance, continuum predictions that do not
    beat the baseline, runs that are not steady."""
    items = []
    own = [c for c in claims["claims"] if c.get("own_tolerance")]
    items += [f"{c['id']}: {c['verdict_text']} — the band is segflow's choice, not the "
              f"paper's ({c['published']['cite']})." for c in own]
    fitted = {c["runs"][0]["case"] for c in claims["claims"]
              if c["verdict"] == FIT and c["runs"]}
    for row in cmp_rows:
        r = dict(zip(cmp_head, row))
        try:
            rc = float(r["rms_c"])
            r0 = float(r.get("baseline_rms") or r["rms_c_static"])
        except (KeyError, ValueError):
            continue
        if not rc < 0.5 * r0:
            what = ("calibration fit" if r.get("role") == "calibration" or r["case"] in fitted
                    else "prediction")
            items.append(f"{r['case']} ({what}): the continuum does not beat the "
                         f"no-segregation baseline twofold (rms_c {rc:.3g} against the "
                         f"baseline's {r0:.3g}).")
    unsteady = {}
    for cl in claims["claims"]:
        for run in cl["runs"]:
            if run["steady"] is False:
                unsteady[run["case"]] = run["steady_note"]
    items += [f"{cid}: not steady ({note}); every number from it that needs a steady state is "
              "marked not resolved." for cid, note in sorted(unsteady.items())]
    if not items:
        return ""
    lis = "".join(f"<li>{esc(x)}</li>" for x in items)
    return f'<section id="caveats"><h2>Read this first</h2><ul>{lis}</ul></section>'

fits_nav = ('<li><a href="#fits">calibration fits</a></li>'
            if any(c["verdict"] == FIT for c in claims["claims"]) else "")
nav = "".join(f'<li><a href="#case-{esc(cid)}">{esc(cid)}</a> ({esc(rec["kind"])}, {rec["dimension"]}D)</li>'
              for cid, rec in P.cases.items())
pages = []
for cid, folder in zip(P.cases, snakemake.input.plots):
    rec = P.cases[cid]
    desc = yaml.safe_dump(rec["case"], sort_keys=False)
    pages.append(
        f'<section class="case" id="case-{esc(cid)}"><h2>Case {esc(cid)}</h2>'
        f"<p>{esc(rec['description'] or '')} <i>cell: {esc(rec['kind'])} ({rec['dimension']}D)"
        f"{', sweep ' + esc(rec['sweep']) if rec['sweep'] else ''}</i></p>"
        f"<details><summary>case description</summary><pre>{esc(desc)}</pre></details>"
        f"{figures(folder)}</section>")
doc = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>segflow campaign {esc(P.campaign)}</title>
<style>
body {{font-family: sans-serif; margin: 2em; max-width: 1100px; color: #222}}
table {{border-collapse: collapse; margin: 1em 0}} td, th {{border: 1px solid #aaa; padding: 3px 8px}}
th {{background: #e8eef6}} figure {{display: inline-block; margin: 0.5em; vertical-align: top; max-width: 520px}}
img {{max-width: 100%}} figcaption {{font-size: 85%}} .prov {{color: #666; font-size: 80%}}
section.case {{border-top: 2px solid #36c; margin-top: 2em}}
td.ok {{background: #d8f0d8}} td.bad {{background: #f6d0d0}} td.open {{background: #f4ecc8}} td.fit {{background: #e4e4f4}}
table.claims {{font-size: 85%}} #caveats {{background: #fff6e0; padding: 0.2em 1em}} pre {{font-size: 75%; background: #f6f6f6}}
</style></head><body>
<h1>segflow campaign: {esc(P.campaign)}</h1>
<p>Continuum parameters used: <b>{esc(P.parameters)}</b>. Cases: {len(P.cases)}.</p>
<ul>{nav}<li><a href="#validation">validation against the source papers</a></li>
<li><a href="#predictions">out-of-sample predictions</a></li>{fits_nav}</ul>
{caveats()}
{validation_section()}
<section id="calibration"><h2>Calibration parameters</h2>
{table(["parameter", "calibrated", "paper", "how"], cal_rows)}
{figures(snakemake.input.calibration_plots)}</section>
<section id="comparison"><h2>Comparison: DEM vs continuum (fits and predictions)</h2>
<p>rms_c: RMS concentration error over the windows after the first; rms_c_static: the same for a
model that does not segregate at all (reference); com_err: largest centre-of-mass difference / bed
depth; velocity_err: RMS velocity error / max DEM velocity at steady state (NGF, chutes only).</p>
{table(lines[0].split(chr(9)), cmp_rows)}</section>
{''.join(pages)}
</body></html>
"""
write_text_atomic(snakemake.output[0], doc)
print(f"report: {len(doc)} bytes, {len(pages)} case pages", file=sys.stderr)
