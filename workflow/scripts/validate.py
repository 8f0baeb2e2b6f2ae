"""Validation of one campaign: the per-run records (records.json), the claims built from them
(claims.json, claims.tsv) and their Markdown table (claims.md). Glue over postprocess.validation:
the claims come from records.json through the same function the regeneration test calls."""

import datetime as _dt
import json
import sys
from pathlib import Path

import h5py

from postprocess import read_fields
from postprocess import validation as V
from postprocess.steady import read_thermo
from segflow import __version__
from segflow.h5io import write_text_atomic
from segflow.provenance import software_versions, to_json

sys.stderr = open(snakemake.log[0], "w")
P, out = snakemake.params, snakemake.output


def fields(path):
    """Field datasets; profiles get their depth coordinate as ``z`` (``y`` in 2D files)."""
    f = read_fields(path)
    if "depth" in f:
        f.setdefault("z", f["depth"])
    return f


def meas(cid):
    return json.loads(Path(f"results/measurements/{cid}.json").read_text())


def thermo(cid):
    """Kinetic energy per thermo row of the DEM run (the steadiness test's series)."""
    try:
        return read_thermo(f"results/dem/{cid}", "ke")
    except (OSError, KeyError, ValueError) as err:
        print(f"{cid}: no thermo kinetic energy ({err})", file=sys.stderr)
        return None


def info(cid):
    """The production time the run really had (continued in chunks to max_duration)."""
    return V.run_info(cid, P.cases[cid]["case"], P.cases[cid]["n_flowing"], meas=meas(cid))


def engine(cid):
    """``name version`` of the engine that ran a case (its run.json provenance)."""
    eng = json.loads(Path(f"results/dem/{cid}/run.json").read_text()).get("engine") or {}
    return f"{eng.get('name', '?')} {eng.get('version', '?')}"


def comparison(cid):
    """A continuum record: the comparison's numbers, and its role, band and fitted-on cases
    where the comparison records them (the record's role is authoritative: a calibration
    chute with replicas is predicted leave-one-out); a configured calibration run whose
    comparison names no role is a calibration."""
    c = json.loads(Path(f"results/comparison/{cid}.json").read_text())
    rec = {"info": info(cid), "rms_c": c["rms_c"], "rms_c_static": c["rms_c_static"]}
    rec |= {k: c[k] for k in ("role", "fitted_on", "ratio", "ratio_err", "baseline_rms",
                              "rms_c_band", "band", "err", "rms_c_static_err", "flow_model",
                              "velocity_err_steady", "velocity_err_steady_err",
                              "velocity_inside_band", "slip_d", "coupled_ngf", "material",
                              "calibration_material")
            if c.get(k) is not None}
    if "role" not in rec and cid in P.calibration:
        rec["role"] = "calibration"
    return rec


ids = P.ids
shear = [V.shear_record(meas(c), fields(f"results/fields/{c}.h5"), P.cases[c]["case"], c,
                        P.cases[c]["n_flowing"], thermo=thermo(c)) for c in ids["shear"]]
chutes, chutes2d = [], []
for cid in ids["chute"] + ids["chute2d"]:
    rec = V.chute_record(meas(cid), fields(f"results/fields/{cid}.h5"), P.cases[cid]["case"],
                         cid, P.cases[cid]["n_flowing"], thermo=thermo(cid))
    if cid in P.tracked:
        rec.update(V.tracked_contacts(f"results/dem/{cid}", n_track=P.n_track))
    if cid in ids["chute2d"]:
        # the 2D study's contact classes: over the whole run (its section 3)
        rec["qp_contacts"] = V.contact_class_series(f"results/dem/{cid}")
    (chutes if cid in ids["chute"] else chutes2d).append(rec)
comparisons = [comparison(c) for c in ids["chute"] + ids["chute2d"] + ids["annular"]
               + ids.get("split_bottom", [])]
annular = []
for cid in ids["annular"]:
    with h5py.File(f"results/continuum/{cid}.h5") as fh:
        cc = fh["c"][()]
        fitted = cid in json.loads(fh.attrs.get("info", "{}")).get("fitted_on", [])
    annular += V.annular_records(fields(f"results/fields/{cid}.h5"), cc, P.cases[cid]["case"],
                                 cid, P.cases[cid]["n_flowing"], meas(cid), thermo=thermo(cid),
                                 continuum_fitted=fitted)
split_bottom = []
for cid in ids.get("split_bottom", []):
    with h5py.File(f"results/continuum/{cid}.h5") as fh:
        om = fh["omega"][()] if "omega" in fh else None  # the column model has no flow
        radial = json.loads(fh.attrs.get("info", "{}")).get("radial")
    split_bottom.append(V.split_bottom_record(fields(f"results/fields/{cid}.h5"), om,
                                              P.cases[cid]["case"], cid,
                                              P.cases[cid]["n_flowing"], meas(cid),
                                              thermo=thermo(cid),
                                              slip_from=radial["slip_from"] if radial
                                              else None))

engines = {cid: engine(cid) for cid in sorted(P.cases)}
# created_utc: the date the README table's sentence gives for the records
prov = {"stage": "validation", "campaign": P.campaign, "records_from": P.records_from,
        "created_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "segflow_version": __version__, "software": software_versions(),
        "engine": ", ".join(sorted(set(engines.values()))), "engines": engines,
        "cases": {cid: P.cases[cid]["case"] for cid in sorted(P.cases)}}
records = {"shear": shear, "chutes": chutes, "chutes2d": chutes2d, "comparisons": comparisons,
           "annular": annular, "split_bottom": split_bottom}
write_text_atomic(out.records, to_json(V.records_document(records, prov)))
claims = V.claims_from_records(out.records)
V.write_claims(out.claims, claims, prov)
head = ["source", "claim", "published", "segflow", "grains", "duration", "verdict", "why"]
write_text_atomic(out.table, "\n".join("\t".join(r) for r in [head, *V.claims_table(claims)])
                  + "\n")
write_text_atomic(out.markdown,
                  V.render_markdown(json.loads(Path(out.claims).read_text())) + "\n")
for c in claims:
    print(f"{c.id}: {c.value_text} -> {c.verdict_text} {c.reason}", file=sys.stderr)
