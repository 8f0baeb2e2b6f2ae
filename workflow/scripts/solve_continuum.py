"""Continuum prediction of one chute or annular case, started from the DEM initial state.

Chutes: 1D segregation through the depth (``_model``) and the steady NGF velocity profile
(continuum.ngf.inclined_plane). Annular cell: the same 1D model in each radial column, driven by
that column's DEM shear rate (a column model, not the coupled axisymmetric solver), and the
steady axisymmetric NGF flow (continuum.ngf.annular) between the wall grains' faces, no slip at
the turning inner wall, a fixed rough (or stress-free flat) bottom.
"""

import sys
from pathlib import Path

import numpy as np
import yaml

sys.path.append(str(Path(snakemake.scriptdir)))
import _model  # noqa: E402

import postprocess as pp  # noqa: E402
from continuum import ParameterError  # noqa: E402
from continuum.ngf import NGFParams, annular, inclined_plane  # noqa: E402
from scipy.interpolate import RegularGridInterpolator  # noqa: E402
from segflow.h5io import Dataset, write_h5  # noqa: E402
from segflow.provenance import provenance  # noqa: E402

sys.stderr = open(snakemake.log[0], "w")
cal = yaml.safe_load(Path(snakemake.input.calibration).read_text())
which = snakemake.params.selected
par = cal[which]
dem = pp.read_case(snakemake.input.dem)
case = dem.description
f = _model.read_fields(snakemake.input.fields)
t_out = f["t"] - f["t"][0]
data = {"t": Dataset(t_out, "time", "time since the first DEM window", dims=("t",))}
info = {}

if dem.kind == "chute":
    z = f["z"]
    gd, inertial, dbar = _model.flow_profiles(f)
    S, D = _model.coefficients(gd, inertial, dbar, par)
    c0 = _model.fill_nan(f["c_large"][0])
    res = _model.solve_1d(z, c0, t_out, S, D, steps=snakemake.params.steps)
    data |= {"z": Dataset(z, "length", "depth coordinate (bin centres)", dims=("z",)),
             "c": Dataset(res.c, "1", "large-grain concentration (n_t, n_z)", dims=("t", "z")),
             "S": Dataset(S, "length/time", "segregation rate S(z)", dims=("z",)),
             "D": Dataset(D, "length^2/time", "diffusivity D(z)", dims=("z",))}
    # steady NGF velocity on the same bed, with the selected mu(I) parameters
    theta = np.radians(case["cell"]["angle_deg"])
    h = float(f["edges"][-1] - f["edges"][0])
    phi = float(np.nanmean(f["phi"][-1]))
    d_mean = float(np.mean(dbar))
    try:
        ngf = NGFParams(mu_s=par["mu_s"], mu_2=par["mu_2"], I_0=par["I_0"], A=par["A"])
        n = max(50, int(np.ceil(h / (0.4 * par["A"] * d_mean))))
        flow = inclined_plane(h, theta, d_mean, params=ngf, n=n, G=float(np.linalg.norm(dem.gravity)),
                              rho_s=case["grains"]["density"], phi=phi)
        zf = flow.coords["z"] + f["edges"][0]
        v = np.interp(z, zf, flow.fields["velocity"][0])
        info["ngf"] = "ok"
    except (ParameterError, ValueError, RuntimeError) as err:
        print(f"NGF inclined plane not solvable with {which} parameters: {err}", file=sys.stderr)
        v = np.full_like(z, np.nan)
        info["ngf"] = f"failed: {err}"
    data["velocity"] = Dataset(v, "length/time", "steady NGF downslope velocity at the bins",
                               dims=("z",))
else:
    r, z = f["r"], f["z"]
    omega = np.nanmean(f["omega"][1:] if f["t"].size > 1 else f["omega"], axis=0)  # (nr, nz)
    gd = np.abs(r[:, None] * np.gradient(np.nan_to_num(omega), r, axis=0))
    c_all = np.empty((t_out.size, r.size, z.size))
    dbar = np.nanmean(f["mean_diameter"], axis=0)
    for i in range(r.size):
        g_i = np.maximum(_model.fill_nan(gd[i]), 1e-6)
        d_i = _model.fill_nan(dbar[i])
        p_i = np.nan_to_num(np.nanmean(f["pressure"][:, i], axis=0), nan=1.0)
        rho = case["grains"]["density"]
        I_i = np.clip(g_i * d_i / np.sqrt(np.maximum(p_i, 1e-9) / rho), 1e-3, None)
        S, D = _model.coefficients(g_i, I_i, d_i, par)
        c_all[:, i] = _model.solve_1d(z, _model.fill_nan(f["c_large"][0, i]), t_out, S, D, steps=snakemake.params.steps).c
    data |= {"r": Dataset(r, "length", "radial bin centres", dims=("r",)),
             "z": Dataset(z, "length", "vertical bin centres", dims=("z",)),
             "c": Dataset(c_all, "1", "large-grain concentration (n_t, n_r, n_z), column model",
                          dims=("t", "r", "z")),
             "shear_rate": Dataset(gd, "1/time", "r d(omega)/dr from the DEM", dims=("r", "z"))}
    geom = dem.geometry
    face = 0.5 * geom.wall_grain_diameter
    G = float(np.linalg.norm(dem.gravity))
    d_mean = float(np.nanmean(dbar))
    try:
        ngf = NGFParams(mu_s=par["mu_s"], mu_2=par["mu_2"], I_0=par["I_0"], A=par["A"])
        R_i, R_o = geom.inner_radius + face, geom.outer_radius - face
        flow = annular(R_i, R_o, geom.height, geom.omega, d_mean, params=ngf,
                       nr=40, nz=40, G=G, rho_s=case["grains"]["density"],
                       phi=float(case["cell"].get("packing", 0.6)),  # bulk, not wall-smoothed
                       bottom="fixed" if case["cell"].get("bottom", "rough") == "rough"
                       else "stress_free")
        om = np.asarray(flow.fields["omega"][0])
        interp = RegularGridInterpolator((flow.coords["r"], flow.coords["z"]), om,
                                         bounds_error=False, fill_value=None)
        rr, zz = np.meshgrid(r, z, indexing="ij")
        inside = (rr >= R_i) & (rr <= R_o) & (zz <= geom.height)
        omega_ngf = np.where(inside, interp(np.stack([rr, zz], axis=-1)), np.nan)
        info["ngf"] = "ok"
    except (ParameterError, ValueError, RuntimeError) as err:
        print(f"NGF annular not solvable with {which} parameters: {err}", file=sys.stderr)
        omega_ngf = np.full((r.size, z.size), np.nan)
        info["ngf"] = f"failed: {err}"
    data["omega"] = Dataset(omega_ngf, "1/time", "steady NGF angular velocity at the DEM bins",
                            dims=("r", "z"))
    data["wall_speed"] = Dataset(geom.wall_speed, "length/time", "inner wall speed R_i Omega")
# units in words ("length/time") are written in the case's unit system (segflow.h5io)
write_h5(snakemake.output[0], data, kind="continuum",
         provenance=provenance(case=case, stage="continuum",
                               inputs={"fields": snakemake.input.fields, "parameters": which,
                                       "values": par}),
         attrs={"parameters": which, "units_system": dem.units, "info": info})
print(f"continuum {snakemake.wildcards.case}: {which} parameters, {info}", file=sys.stderr)
