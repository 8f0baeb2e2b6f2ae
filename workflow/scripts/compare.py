"""Errors of the continuum against the DEM (one case): the comparison record (docs/continuum.md)."""

import json
import sys
from pathlib import Path

import h5py
import numpy as np

from continuum import compare
from continuum.calibration import read_profile_fields
from continuum.prediction import file_sha256
from segflow.h5io import read_provenance, write_text_atomic

sys.stderr = open(snakemake.log[0], "w")
inp = snakemake.input
f = read_profile_fields(inp.fields)
with h5py.File(inp.continuum) as fh:
    chute = "z_edges" in fh    # a chute prediction on its own grid
    has_coupled = "c_coupled" in fh
    cc = fh["c"][()]
    # a rotating cell's prediction: its runs at C_sr - sigma, C_sr, C_sr + sigma
    band = fh["c_band"][()] if "c_band" in fh else None
    v_ngf = fh["velocity"][()] if "velocity" in fh else None
    omega_ngf = fh["omega"][()] if "omega" in fh else None
    wall_speed = float(fh["wall_speed"][()]) if "wall_speed" in fh else None
    which = fh.attrs["parameters"]
    info = json.loads(fh.attrs.get("info", "{}"))
coupled = info.get("coupled")  # annular: the coupled model
c_dem, phi, z = f["c_large"], np.nan_to_num(f["phi"], nan=0.0), f["z"]
replicas, baseline = [], None
if chute:
    # to the DEM's windows and bins, through the DEM's coarse-graining kernel
    members, baseline, v_ngf = compare.prediction_on_dem(inp.continuum, inp.fields, f["t"],
                                                         f["edges"])
    for path in inp.replicas:   # at the same heights above the base top
        r = read_profile_fields(path, ["c_large", "edges", "z", "t"])
        replicas.append(np.stack([np.interp(z - f["edges"][0], r["z"] - r["edges"][0], row,
                                            right=np.nan) for row in r["c_large"]]))
else:
    members = band if band is not None else cc[None]
judged = compare.judged_errors(members, c_dem, phi, replicas=replicas, baseline=baseline)
coupled_ngf, flow = None, {}
if chute:
    from continuum.slip import dem_velocity_profile

    # the NGF flow against the DEM's over its steady windows (the kinetic energy's; the last
    # half without one, as the calibration's flow check), in the band its own windows span
    meas = json.loads(Path(inp.measurements).read_text())
    t_ke = ((meas.get("steady") or {}).get("ke") or {}).get("t_start")
    dem_v = dem_velocity_profile(f, t_ke)
    v_at = np.interp(dem_v["z"], z - f["edges"][0], v_ngf)
    diff, top = v_at - dem_v["v"], abs(float(dem_v["v"][-1]))
    flow = {"velocity_err_steady": float(np.sqrt(np.mean(diff**2)) / top),
            # the DEM mean profile's own noise (window scatter over sqrt(windows)) on it
            "velocity_err_steady_err": float(np.sqrt(np.nanmean(dem_v["band"] ** 2)
                                                     / dem_v["n_windows"]) / top),
            "velocity_inside_band": float(np.mean(np.abs(diff) <= dem_v["band"])),
            "velocity_surface_ratio": float(v_at[-1] / dem_v["v"][-1]),
            "velocity_profile": {"z": dem_v["z"].tolist(), "dem": dem_v["v"].tolist(),
                                 "band": dem_v["band"].tolist(), "ngf": v_at.tolist()}}
    if has_coupled:   # the poster's model: flow predicted with the concentration
        mc, _, _ = compare.prediction_on_dem(inp.continuum, inp.fields, f["t"], f["edges"],
                                             key="c_coupled")
        coupled_ngf = compare.judged_errors(mc, c_dem, phi, replicas=replicas,
                                            baseline=baseline)
central = members[members.shape[0] // 2]
h = float(z[-1] - z[0] + (z[1] - z[0]))
err = compare.concentration_errors(central, c_dem, phi)
com_dem = compare.centre_of_mass(z, c_dem, phi)
com_con = compare.centre_of_mass(z, central, phi)
if snakemake.params.cell["kind"] in ("annular", "split_bottom"):
    # azimuthal velocity r*omega of the last window against steady NGF, in the bed
    vel_err = (compare.velocity_error_annular(f["r"], omega_ngf, f["omega"][-1], phi[-1],
                                              wall_speed)
               if omega_ngf is not None else float("nan"))
else:
    vel_err = (compare.velocity_error_profile(v_ngf, f["velocity"][-1][:, 0])
               if v_ngf is not None else float("nan"))
out = {
    "case": snakemake.wildcards.case, "parameters": str(which),
    "role": info.get("role", "calibration"), "fitted_on": info.get("fitted_on", []),
    **judged,
    "prediction_sha256": file_sha256(inp.continuum),
    "inputs_sha256": info.get("inputs_sha256", {}),
    "replicas": [str(p) for p in inp.replicas],
    "S_r": info.get("S_r"), "S_r_err": info.get("S_r_err"), "S_r_from": info.get("S_r_from"),
    # the no-segregation model that holds the DEM's own first window (not known beforehand)
    "rms_c_static": err.rms_c_static, "baseline_ratio": err.baseline_ratio,
    "com_err": float(np.max(np.abs(com_con - com_dem)) / h),
    "com_dem": com_dem.tolist(), "com_continuum": com_con.tolist(), "t": f["t"].tolist(),
    "velocity_err": vel_err, **flow,
    "slip_d": info.get("slip_d"),
    "radial": info.get("radial"),   # a rotating cell's C_sr and wall slip from other runs
    # a chute's contact law and that of the grains its mu(I) was calibrated on
    "material": info.get("material"), "calibration_material": info.get("calibration_material"),
    "c_range_dem": [float(np.nanmin(f["c_large"])), float(np.nanmax(f["c_large"]))],
    "c_range_continuum": [float(central.min()), float(central.max())],
    "flow_from": info.get("flow_from"), "flow_model": info.get("flow"),
    # the large grains' share of the solids in the DEM's bins at the first window: where the
    # two differ, grains outside the bins (a dilute or still settling top) shift the profile
    "large_share_dem": float(np.sum(phi[0] * np.nan_to_num(c_dem[0])) / np.sum(phi[0])),
    "large_share_prediction": float(np.sum(phi[0] * central[0]) / np.sum(phi[0])),
    "provenance": {"fields": read_provenance(inp.fields)["created_utc"],
                   "continuum": read_provenance(inp.continuum)["created_utc"]},
}
if coupled_ngf is not None:
    out["coupled_ngf"] = coupled_ngf
if isinstance(coupled, dict):  # errors of the coupled axisymmetric model (continuum.coupled_dem)
    out["coupled"] = coupled
    out |= {k: coupled[k] for k in ("C_sr", "C_sr_err", "C_sr_used", "C_sr_resolved",
                                    "v_rms_wall", "v_rms_bulk", "centroid_r_err",
                                    "centroid_z_err", "mass_drift")}
elif coupled is not None:
    out["coupled"] = str(coupled)
write_text_atomic(snakemake.output[0], json.dumps(out, indent=1))
print({k: out[k] for k in ("role", "rms_c", "rms_c_band", "ratio", "ratio_err", "com_err",
                           "velocity_err")}, file=sys.stderr)
