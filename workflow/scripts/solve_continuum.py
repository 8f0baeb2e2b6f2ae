"""Continuum glue: one chute or rotating (annular, split-bottom) case to HDF5.

Chutes: continuum.prediction.predict_chute from the rendered case and a calibration fitted
without this run (its DEM is not an input); the file records the SHA-256 of both inputs, the
role and the runs the parameters were fitted on. Rotating cells: the coupled axisymmetric model
from the DEM's first window (continuum.coupled_dem.coupled_prediction). A judged one (role
"prediction") takes C_sr and the wall slip from the fits on the other rotating runs of its grains
(continuum.calibration.radial_parameters; rule fit_radial) and is solved at C_sr - sigma, C_sr,
C_sr + sigma (``c_band``, the prediction's band); a calibration one fits both on the run itself
(rule fit_radial writes that fit alone). Should the coupled model fail (an NGF solve that does not
converge, a grid it cannot resolve), the per-column 1D model (continuum.from_dem
.annular_prediction), and the file says which ran (info["model"]).
"""

import json
import sys
from pathlib import Path

import yaml

import postprocess as pp
from continuum import ConvergenceError, ParameterError
from continuum.calibration import (
    grain_identity,
    material_of,
    radial_parameters,
    read_profile_fields,
    rotating_parameters,
    segregation_parameters,
)
from continuum.coupled_dem import coupled_prediction
from continuum.from_dem import annular_prediction, dem_case
from continuum.prediction import dem_run_end, file_sha256, predict_chute
from segflow.case import case_to_dict, derive, load_case
from segflow.h5io import Dataset, write_h5
from segflow.provenance import provenance

sys.stderr = open(snakemake.log[0], "w")
inp, P = snakemake.input, snakemake.params
cal = yaml.safe_load(Path(inp.calibration).read_text())
which, case_id = P.selected, snakemake.wildcards.case
hashes = {"calibration": file_sha256(inp.calibration)}
if P.cell["kind"] == "chute":
    case = load_case(inp.case)
    hashes["case"] = file_sha256(inp.case)
    dim = P.cell["dimension"]
    par, sr_from = segregation_parameters(cal[which], dim)
    # the calibration chutes' flows of this dimension (a record fitted without this run
    # holds none of its own; a sole calibration chute's fit uses its own flow)
    flows = [f for f in (cal.get("flows") or {}).values() if f["dimension"] == dim]
    data, info = predict_chute(case, par, flows, nbins=P.nbins, t_end=dem_run_end(case),
                               gravity=derive(case).gravity, steps=P.steps)
    info["model"] = "chute_prediction"
    # the grains whose mu(I) the flow is solved with, and this case's (material_of)
    mu_rec = (cal.get("uncertainty") or {}).get("mu_I_2d" if dim == 2 else "mu_I") or {}
    info |= {"material": list(material_of(case.contact)),
             "calibration_material": mu_rec.get("material")}
    description, units = case_to_dict(case), case.units
else:
    dem = pp.read_case(inp.dem)
    description, units = dem.description, dem.units
    fields = read_profile_fields(inp.fields)
    hashes["fields"] = file_sha256(inp.fields)
    par, sr_from = rotating_parameters(cal, which, dem)
    options, radial = {}, None
    if P.role == "prediction":   # C_sr and the wall slip from the other rotating runs' fits
        fits = [json.loads(Path(p).read_text()) for p in inp.radial]
        hashes |= {f"radial:{f['case']}": file_sha256(p) for f, p in zip(fits, inp.radial)}
        radial = radial_parameters(fits, geometry=P.cell["kind"],
                                   grains=grain_identity(dem_case(dem).grains))
        C, dC = radial["C_sr"], radial["C_sr_err"]
        options = {"C_sr": C, "C_sr_values": sorted({max(C - dC, 0.0), C, C + dC}),
                   "slip": radial["slip_length"]}
    try:
        data, info = coupled_prediction(fields, dem, par, **options)
    except (ConvergenceError, ParameterError) as err:
        print(f"coupled model failed, column model instead: {err}", file=sys.stderr)
        data, info = annular_prediction(fields, dem, par, steps=P.steps)
        info |= {"model": "column", "coupled": f"failed: {err}"}
        radial = None
    if radial is not None:   # the band: the runs at C_sr - sigma, C_sr, C_sr + sigma
        sweep = list(data["C_sr_sweep"].data)
        at = [sweep.index(v) for v in (max(C - dC, 0.0), C, C + dC)]
        data["c_band"] = Dataset(data["c_sweep"].data[at], "1",
                                 "concentration at C_sr - sigma, C_sr, C_sr + sigma (the "
                                 "prediction's band)", dims=("member", "t", "r", "z"))
        info["radial"] = radial
fitted_on = list(cal.get("fitted_on", []))
if info.get("radial"):
    fitted_on += [c for c in info["radial"]["C_sr_from"] if c not in fitted_on]
if P.role == "calibration" and case_id not in fitted_on:
    fitted_on.append(case_id)  # a fit on the run itself
info |= {"S_r_from": sr_from, "role": P.role, "fitted_on": fitted_on,
         "inputs_sha256": hashes, "S_r": float(par["S_r"]),
         "S_r_err": float(par.get("S_r_err", float("nan"))),
         "slip_d": float(par.get("slip_d", float("nan"))),
         "mu_I": {k: float(par[k]) for k in ("mu_s", "mu_2", "I_0", "A") if k in par},
         "mu_I_from": par.get("mu_I_from", "the calibration chutes")}
write_h5(snakemake.output[0], data, kind="continuum",
         provenance=provenance(case=description, stage="continuum",
                               inputs={**dict(inp.items()), "parameters": which,
                                       "values": par}),
         attrs={"parameters": which, "units_system": units,
                "info": info})
print(f"continuum {case_id}: {which} parameters, {info}", file=sys.stderr)
