"""Errors of the continuum prediction against the DEM (one case)."""

import json
import sys
from pathlib import Path

import h5py
import numpy as np

sys.path.append(str(Path(snakemake.scriptdir)))
import _model  # noqa: E402

from continuum import compare  # noqa: E402
from segflow.h5io import read_provenance, write_text_atomic  # noqa: E402

sys.stderr = open(snakemake.log[0], "w")
f = _model.read_fields(snakemake.input.fields)
with h5py.File(snakemake.input.continuum) as fh:
    cc = fh["c"][()]
    v_ngf = fh["velocity"][()] if "velocity" in fh else None
    omega_ngf = fh["omega"][()] if "omega" in fh else None
    wall_speed = float(fh["wall_speed"][()]) if "wall_speed" in fh else None
    which = fh.attrs["parameters"]
    coupled = json.loads(fh.attrs.get("info", "{}")).get("coupled")  # annular: coupled model
c_dem, phi, z = f["c_large"], np.nan_to_num(f["phi"], nan=0.0), f["z"]
h = float(z[-1] - z[0] + (z[1] - z[0]))
err = compare.concentration_errors(cc, c_dem, phi)
com_dem = compare.centre_of_mass(z, c_dem, phi)
com_con = compare.centre_of_mass(z, cc, phi)
if snakemake.params.cell["kind"] == "annular":
    # azimuthal velocity r*omega of the last window against steady NGF, in the bed
    vel_err = (compare.velocity_error_annular(f["r"], omega_ngf, f["omega"][-1], phi[-1],
                                              wall_speed)
               if omega_ngf is not None else float("nan"))
else:
    vel_err = (compare.velocity_error_profile(v_ngf, f["velocity"][-1][:, 0])
               if v_ngf is not None else float("nan"))
out = {
    "case": snakemake.wildcards.case, "parameters": str(which),
    "rms_c": err.rms_c, "rms_c_static": err.rms_c_static,
    "baseline_ratio": err.baseline_ratio, "n_compared": err.n_compared,
    "com_err": float(np.max(np.abs(com_con - com_dem)) / h),
    "com_dem": com_dem.tolist(), "com_continuum": com_con.tolist(), "t": f["t"].tolist(),
    "velocity_err": vel_err,
    "c_range_dem": [float(np.nanmin(f["c_large"])), float(np.nanmax(f["c_large"]))],
    "c_range_continuum": [float(cc.min()), float(cc.max())],
    "provenance": {"fields": read_provenance(snakemake.input.fields)["created_utc"],
                   "continuum": read_provenance(snakemake.input.continuum)["created_utc"]},
}
if isinstance(coupled, dict):  # errors of the coupled axisymmetric model (continuum.coupled_dem)
    out["coupled"] = coupled
    out |= {k: coupled[k] for k in ("C_sr", "C_sr_err", "C_sr_used", "C_sr_resolved",
                                    "v_rms_wall", "v_rms_bulk", "centroid_r_err",
                                    "centroid_z_err", "mass_drift")}
elif coupled is not None:
    out["coupled"] = str(coupled)
write_text_atomic(snakemake.output[0], json.dumps(out, indent=1))
print({k: out[k] for k in ("rms_c", "rms_c_static", "com_err", "velocity_err")}, file=sys.stderr)
