"""Self-contained HTML report: figures embedded as base64 PNG, a page (section) per case."""

import base64
import html
import json
import sys
from pathlib import Path

import yaml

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


def fmt(x):
    return f"{x:.4g}" if isinstance(x, float) else str(x)


keys = ["kappa", "D_a", "D_b", "S_r", "mu_s", "mu_2", "I_0", "A"]
c, p = cal["calibrated"], cal["paper"]
cal_rows = [[k, f"{fmt(c[k])} ± {fmt(c.get(k + '_err', float('nan')))}",
             f"{fmt(p[k])}" + (f" ± {fmt(p[k + '_err'])}" if k + "_err" in p else ""),
             cal["notes"].get(k if k in cal["notes"] else {"D_a": "D_z", "D_b": "D_z", "mu_s": "mu_I",
                              "mu_2": "mu_I", "I_0": "mu_I"}.get(k, k), "")] for k in keys]
lines = Path(snakemake.input.comparison).read_text().strip().splitlines()
cmp_rows = [ln.split("\t") for ln in lines[1:]]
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
section.case {{border-top: 2px solid #36c; margin-top: 2em}} pre {{font-size: 75%; background: #f6f6f6}}
</style></head><body>
<h1>segflow campaign: {esc(P.campaign)}</h1>
<p>Continuum parameters used: <b>{esc(P.parameters)}</b>. Cases: {len(P.cases)}.</p>
<ul>{nav}</ul>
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
