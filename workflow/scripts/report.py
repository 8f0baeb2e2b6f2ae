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
VERDICT_CLASS = {"agrees": "ok", "disagrees": "bad", "not resolved at this size": "open"}


def validation_section():
    """The validation table: one row per published claim (postprocess.validation)."""
    head = ["source", "claim", "published", "segflow", "grains", "duration", "verdict", "why"]
    body = []
    for cl in claims["claims"]:
        cells = [cl["source"], cl["claim"], cl["published"]["text"], cl["value_text"],
                 cl["grains"], cl["duration"], cl["verdict"],
                 "; ".join(x for x in (cl["reason"], cl["note"]) if x)]
        short = cl.get("source_short", cl["source"])
        tds = f'<td title="{esc(cl["source"])}">{esc(short)}</td>'
        tds += "".join(f"<td>{esc(str(x))}</td>" for x in cells[1:6])
        tds += f'<td class="{VERDICT_CLASS.get(cl["verdict"], "")}">{esc(cl["verdict"])}</td>'
        tds += f"<td>{esc(cells[7])}</td>"
        body.append(f'<tr id="claim-{esc(cl["id"])}">{tds}</tr>')
    th = "".join(f"<th>{esc(h)}</th>" for h in head)
    n = claims["counts"]
    return (f'<section id="validation"><h2>Validation against the source papers</h2>'
            f"<p>{n.get('agrees', 0)} claims agree, {n.get('disagrees', 0)} disagree, "
            f"{n.get('not resolved at this size', 0)} are not resolved at this size. A value "
            "agrees when it lies within 2 sigma of the published value (errors combined), "
            "disagrees beyond that, and is not resolved when its error bar is wider than the "
            "published band, a run behind it is not steady, or the campaign has no run of its "
            "kind. Durations are in t/√(d/g) (gravity-driven cells) or shear strains γ̇t; "
            "paper-scale runs for the unresolved claims: <code>config/paper.yaml</code>.</p>"
            f'<table class="claims"><tr>{th}</tr>{"".join(body)}</table></section>')


def caveats():
    """Plain statements: cases the continuum does not beat, runs that are not steady."""
    items = []
    for row in cmp_rows:
        r = dict(zip(cmp_head, row))
        try:
            rc, r0 = float(r["rms_c"]), float(r["rms_c_static"])
        except (KeyError, ValueError):
            continue
        if not rc < 0.5 * r0:
            items.append(f"{r['case']}: the continuum does not beat the no-segregation baseline "
                         f"twofold (rms_c {rc:.3g} against {r0:.3g}).")
    unsteady = {}
    for cl in claims["claims"]:
        for run in cl["runs"]:
            if run["steady"] is False:
                unsteady[run["case"]] = run["steady_note"]
    items += [f"{cid}: not steady ({note}); every number from it is marked not resolved."
              for cid, note in sorted(unsteady.items())]
    if not items:
        return ""
    lis = "".join(f"<li>{esc(x)}</li>" for x in items)
    return f'<section id="caveats"><h2>Read this first</h2><ul>{lis}</ul></section>'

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
td.ok {{background: #d8f0d8}} td.bad {{background: #f6d0d0}} td.open {{background: #f4ecc8}}
table.claims {{font-size: 85%}} #caveats {{background: #fff6e0; padding: 0.2em 1em}} pre {{font-size: 75%; background: #f6f6f6}}
</style></head><body>
<h1>segflow campaign: {esc(P.campaign)}</h1>
<p>Continuum parameters used: <b>{esc(P.parameters)}</b>. Cases: {len(P.cases)}.</p>
<ul>{nav}<li><a href="#validation">validation against the source papers</a></li></ul>
{caveats()}
{validation_section()}
<section id="calibration"><h2>Calibration</h2>
{table(["parameter", "calibrated", "paper", "how"], cal_rows)}
{figures(snakemake.input.calibration_plots)}</section>
<section id="comparison"><h2>Comparison: DEM vs continuum</h2>
<p>rms_c: RMS concentration error over the windows after the first; rms_c_static: the same for a
model that does not segregate at all (reference); com_err: largest centre-of-mass difference / bed
depth; velocity_err: RMS velocity error / max DEM velocity at steady state (NGF, chutes only).</p>
{table(lines[0].split(chr(9)), cmp_rows)}</section>
{''.join(pages)}
</body></html>
"""
write_text_atomic(snakemake.output[0], doc)
print(f"report: {len(doc)} bytes, {len(pages)} case pages", file=sys.stderr)
