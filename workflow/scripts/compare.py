"""Errors of the continuum prediction against the DEM (one case)."""

import json
import sys
from pathlib import Path

import h5py
import numpy as np

sys.path.append(str(Path(snakemake.scriptdir)))
import _model  # noqa: E402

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
c_dem = np.nan_to_num(f["c_large"], nan=0.0)
phi = np.nan_to_num(f["phi"], nan=0.0)
z = f["z"]
h = float(z[-1] - z[0] + (z[1] - z[0]))
later = slice(1, None)
rms_c = float(np.sqrt(np.mean((cc[later] - c_dem[later]) ** 2)))
rms_c0 = float(np.sqrt(np.mean((c_dem[0][None] - c_dem[later]) ** 2)))  # "no segregation" model
if snakemake.params.cell["kind"] == "annular":
    zz = np.broadcast_to(z, c_dem.shape[1:])
    w_dem, w_con = c_dem * phi, cc * phi
    com_dem = (w_dem * zz).sum((1, 2)) / w_dem.sum((1, 2))
    com_con = (w_con * zz).sum((1, 2)) / w_con.sum((1, 2))
    # azimuthal velocity r*omega of the last window against steady NGF, in the bed
    # (phi above half its maximum), relative to the inner wall's speed
    r = f["r"]
    omega_dem = f["omega"][-1]
    bed = (phi[-1] > 0.5 * phi[-1].max()) & np.isfinite(omega_dem)
    if omega_ngf is not None:
        bed &= np.isfinite(omega_ngf)
    wall = wall_speed if wall_speed else float(np.nanmax(np.abs(r[:, None] * omega_dem)))
    vel_err = (float(np.sqrt(np.mean(((omega_ngf - omega_dem) * r[:, None])[bed] ** 2)) / wall)
               if omega_ngf is not None and bed.any() else float("nan"))
else:
    com_dem = _model.com(z, c_dem, phi)
    com_con = _model.com(z, cc, phi)
    v_dem = np.nan_to_num(f["velocity"][-1][:, 0])
    vel_err = (float(np.sqrt(np.mean((v_ngf - v_dem) ** 2)) / np.max(np.abs(v_dem)))
               if v_ngf is not None and np.all(np.isfinite(v_ngf)) else float("nan"))
out = {
    "case": snakemake.wildcards.case, "parameters": str(which),
    "rms_c": rms_c, "rms_c_static": rms_c0,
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
