"""Continuum glue: one chute or annular case from its DEM fields to HDF5.

Chutes: continuum.from_dem.chute_prediction. Annular (and split-bottom) cells: the coupled
axisymmetric model from the DEM's first window (continuum.coupled_dem.coupled_prediction: wall
slip from the first layer, C_sr from the radial centroid drift or its sensitivity); should that
model fail (an NGF solve that does not converge, a grid it cannot resolve), the per-column 1D
model (continuum.from_dem.annular_prediction), and the file says which ran (info["model"]).
"""

import sys
from pathlib import Path

import yaml

import postprocess as pp
from continuum import ConvergenceError, ParameterError
from continuum.calibration import read_profile_fields, segregation_parameters
from continuum.coupled_dem import coupled_prediction
from continuum.from_dem import annular_prediction, chute_prediction
from segflow.h5io import write_h5
from segflow.provenance import provenance

sys.stderr = open(snakemake.log[0], "w")
cal = yaml.safe_load(Path(snakemake.input.calibration).read_text())
which, case_id = snakemake.params.selected, snakemake.wildcards.case
par = cal[which]
dem = pp.read_case(snakemake.input.dem)
steady = cal.get("steady", {}).get(case_id, {})
fields = read_profile_fields(snakemake.input.fields)
par, sr_from = segregation_parameters(par, dem.dimension)
if dem.kind == "chute":
    data, info = chute_prediction(fields, dem, par, steps=snakemake.params.steps,
                                  t_start=steady.get("t_start"))
else:
    try:
        data, info = coupled_prediction(fields, dem, par, t_start=steady.get("t_start"))
    except (ConvergenceError, ParameterError) as err:
        print(f"coupled model failed, column model instead: {err}", file=sys.stderr)
        data, info = annular_prediction(fields, dem, par, steps=snakemake.params.steps,
                                        t_start=steady.get("t_start"))
        info |= {"model": "column", "coupled": f"failed: {err}"}
info["steady"] = steady.get("verdict", "unknown")
info["S_r_from"] = sr_from
write_h5(snakemake.output[0], data, kind="continuum",
         provenance=provenance(case=dem.description, stage="continuum",
                               inputs={"fields": snakemake.input.fields, "parameters": which,
                                       "values": par}),
         attrs={"parameters": which, "units_system": dem.units, "info": info})
print(f"continuum {case_id}: {which} parameters, {info}", file=sys.stderr)
