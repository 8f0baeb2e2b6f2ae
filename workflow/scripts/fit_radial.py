"""Fit glue: the coupled axisymmetric model fitted on one rotating run (C_sr from the DEM's
radial centroid drift, the wall slip from its first radial layer;
continuum.coupled_dem.coupled_prediction), written as the JSON record that
continuum.calibration.radial_parameters reads to predict the other rotating runs."""

import json
import sys

import yaml

import postprocess as pp
from continuum.calibration import grain_identity, read_profile_fields, rotating_parameters
from continuum.coupled_dem import coupled_prediction
from continuum.from_dem import dem_case
from continuum.prediction import file_sha256
from segflow.h5io import write_text_atomic
from segflow.provenance import provenance

sys.stderr = open(snakemake.log[0], "w")
inp, case_id = snakemake.input, snakemake.wildcards.case
cal = yaml.safe_load(open(inp.calibration))
dem = pp.read_case(inp.dem)
par, _ = rotating_parameters(cal, snakemake.params.selected, dem)
_, info = coupled_prediction(read_profile_fields(inp.fields), dem, par)
fit = info["coupled"]
record = {
    "case": case_id, "geometry": dem.kind, "grains": grain_identity(dem_case(dem).grains),
    **{k: fit[k] for k in ("C_sr", "C_sr_err", "C_sr_resolved", "C_sr_reason", "slip_length",
                           "slip_notes")},
    "inputs_sha256": {"fields": file_sha256(inp.fields),
                      "calibration": file_sha256(inp.calibration)},
    "provenance": provenance(case=dem.description, stage="fit_radial",
                             inputs={k: str(v) for k, v in inp.items()}),
}
write_text_atomic(snakemake.output[0], json.dumps(record, indent=1, default=float))
print(json.dumps({k: record[k] for k in ("case", "C_sr", "C_sr_err", "slip_length")}),
      file=sys.stderr)
