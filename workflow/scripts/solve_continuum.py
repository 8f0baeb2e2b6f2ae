"""Continuum glue: one chute or annular case from its DEM fields (continuum.from_dem) to HDF5."""

import sys
from pathlib import Path

import yaml

import postprocess as pp
from continuum.calibration import read_profile_fields
from continuum.from_dem import annular_prediction, chute_prediction
from segflow.h5io import write_h5
from segflow.provenance import provenance

sys.stderr = open(snakemake.log[0], "w")
cal = yaml.safe_load(Path(snakemake.input.calibration).read_text())
which, case_id = snakemake.params.selected, snakemake.wildcards.case
par = cal[which]
dem = pp.read_case(snakemake.input.dem)
steady = cal.get("steady", {}).get(case_id, {})
solve = chute_prediction if dem.kind == "chute" else annular_prediction
data, info = solve(read_profile_fields(snakemake.input.fields), dem, par,
                   steps=snakemake.params.steps, t_start=steady.get("t_start"))
info["steady"] = steady.get("verdict", "unknown")
write_h5(snakemake.output[0], data, kind="continuum",
         provenance=provenance(case=dem.description, stage="continuum",
                               inputs={"fields": snakemake.input.fields, "parameters": which,
                                       "values": par}),
         attrs={"parameters": which, "units_system": dem.units, "info": info})
print(f"continuum {case_id}: {which} parameters, {info}", file=sys.stderr)
