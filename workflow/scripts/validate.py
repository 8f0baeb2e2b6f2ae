"""Validation rows of one campaign (claims.json, claims.tsv): glue over postprocess.validation."""

import json
import sys
from pathlib import Path

import h5py

from postprocess import read_fields
from postprocess import validation as V
from postprocess.steady import read_thermo
from segflow.h5io import write_text_atomic
from segflow.provenance import provenance

sys.stderr = open(snakemake.log[0], "w")
P, inp = snakemake.params, snakemake.input


def fields(path):
    """Field datasets; profiles get their depth coordinate as ``z`` (``y`` in 2D files)."""
    out = read_fields(path)
    if "depth" in out:
        out.setdefault("z", out["depth"])
    return out


def load(cid):
    rec = P.cases[cid]
    return (json.loads(Path(f"results/measurements/{cid}.json").read_text()),
            fields(f"results/fields/{cid}.h5"), rec["case"], rec["n_flowing"])


def thermo(cid):
    """Kinetic energy per thermo row of the DEM run (the steadiness test's series)."""
    try:
        return read_thermo(f"results/dem/{cid}", "ke")
    except (OSError, KeyError, ValueError) as err:
        print(f"{cid}: no thermo kinetic energy ({err})", file=sys.stderr)
        return None


shear = [V.shear_record(*load(c)[:3], c, P.cases[c]["n_flowing"], thermo=thermo(c))
         for c in P.ids["shear"]]
chutes, chutes2d = [], []
for cid in P.ids["chute"] + P.ids["chute2d"]:
    m, f, case, n = load(cid)
    rec = V.chute_record(m, f, case, cid, n, thermo=thermo(cid))
    if cid in P.tracked:
        rec.update(V.tracked_contacts(f"results/dem/{cid}", n_track=P.n_track))
    if cid in P.ids["chute2d"]:
        # contact classes over the steady frames (the whole second half when not steady)
        t0 = f["t"][rec["steady"]] if rec.get("steady") is not None else None
        rec["qp_contacts"] = V.contact_class_series(f"results/dem/{cid}", start_time=t0)
    (chutes if cid in P.ids["chute"] else chutes2d).append(rec)
comparisons = []
for cid in P.ids["chute"] + P.ids["chute2d"] + P.ids["annular"]:
    cmp_ = json.loads(Path(f"results/comparison/{cid}.json").read_text())
    meas = json.loads(Path(f"results/measurements/{cid}.json").read_text())
    # meas: the production time the run really had (continued in chunks to max_duration)
    info = V.run_info(cid, P.cases[cid]["case"], P.cases[cid]["n_flowing"], meas=meas)
    comparisons.append({"info": info, "rms_c": cmp_["rms_c"], "rms_c_static": cmp_["rms_c_static"]})
annular = []
for cid in P.ids["annular"]:
    with h5py.File(f"results/continuum/{cid}.h5") as fh:
        cc = fh["c"][()]
    meas = json.loads(Path(f"results/measurements/{cid}.json").read_text())
    annular += V.annular_records(fields(f"results/fields/{cid}.h5"), cc, P.cases[cid]["case"],
                                 cid, P.cases[cid]["n_flowing"], meas, thermo=thermo(cid))
claims = V.campaign_claims(shear=shear, chutes=chutes, chutes2d=chutes2d,
                           comparisons=comparisons, annular=annular)
V.write_claims(snakemake.output.claims, claims,
               provenance(stage="validation", inputs={"cases": sorted(P.cases)}))
rows = V.claims_table(claims)
head = ["source", "claim", "published", "segflow", "grains", "duration", "verdict", "why"]
write_text_atomic(snakemake.output.table,
                  "\n".join("\t".join(r) for r in [head, *rows]) + "\n")
for c in claims:
    print(f"{c.id}: {c.value_text} -> {c.verdict} {c.reason}", file=sys.stderr)
