"""Calibration: kappa and D_z law (shear sweep), S_r and mu(I) (chutes); paper values alongside."""

import json
import sys
from pathlib import Path

import numpy as np
import yaml
from scipy.optimize import minimize_scalar

sys.path.append(str(Path(snakemake.scriptdir)))
import _model  # noqa: E402

import postprocess as pp  # noqa: E402
from segflow.h5io import write_text_atomic  # noqa: E402
from segflow.provenance import provenance  # noqa: E402

sys.stderr = open(snakemake.log[0], "w")
P = snakemake.params
paper = dict(P.paper)

# ---- kappa and D_z from the shear sweep
rows = []
for path in snakemake.input.shear:
    m = json.loads(Path(path).read_text())
    dr, df = m["drag"], m["diffusivity"]
    scale = dr["d_bar"] ** 2 * dr["gdot"]
    rows.append({"file": path, "I": dr["I"], "I_err": dr["I_err"], "B": dr["B"],
                 "kappa": dr["kappa"], "kappa_err": dr["kappa_err"],
                 "w_p": dr["w_p"], "w_p_err": dr["w_p_err"],
                 "Dz_scaled": df["D_z"] / scale, "Dz_scaled_err": df["D_z_err"] / scale})
k = np.array([r["kappa"] for r in rows])
ke = np.maximum(np.array([r["kappa_err"] for r in rows]), 1e-12)
w = 1 / ke**2
kappa = float(np.sum(w * k) / np.sum(w))
kappa_err = float(np.sqrt(1 / np.sum(w)))
if len(k) > 1:  # inflate by the scatter when the runs disagree beyond their errors
    chi2 = float(np.sum(w * (k - kappa) ** 2) / (len(k) - 1))
    kappa_err *= max(1.0, np.sqrt(chi2))
I = np.array([r["I"] for r in rows])
y = np.array([r["Dz_scaled"] for r in rows])
ye = np.maximum(np.array([r["Dz_scaled_err"] for r in rows]), 1e-12)
A = np.stack([I**-0.25, I**2], axis=1) / ye[:, None]
if len(rows) >= 2 and np.ptp(I) > 0.02:
    coef, *_ = np.linalg.lstsq(A, y / ye, rcond=None)
    cov = np.linalg.pinv(A.T @ A)
    D_a, D_b = map(float, coef)
    D_a_err, D_b_err = map(float, np.sqrt(np.diag(cov)))
else:  # one inertial number: fit the amplitude with the paper's shape (D_b / D_a fixed)
    shape = I**-0.25 + paper["D_b"] / paper["D_a"] * I**2
    a = float(np.sum(y * shape / ye**2) / np.sum(shape**2 / ye**2))
    D_a, D_a_err = a, float(np.sqrt(1 / np.sum(shape**2 / ye**2)))
    D_b, D_b_err = a * paper["D_b"] / paper["D_a"], D_a_err * paper["D_b"] / paper["D_a"]

# ---- mu(I): the calibration chute's steady interior bins and the shear cells' steady states.
# A steady uniform chute has mu = tan(theta) at every depth (only I varies), so one slope
# alone cannot fix mu(I); the shear sweep adds points at other (I, mu) (da Cruz et al. 2005).
fields = dict(zip(P.chute_ids, snakemake.input.chute_fields))
fc = _model.read_fields(fields[P.calibration_chute])
half = slice(fc["t"].size // 2, None)
I_chute = fc["inertial_number"][half][:, 2:-2].ravel()
mu_chute = fc["mu"][half][:, 2:-2].ravel()
I_shear, mu_shear = [], []
for path in snakemake.input.shear_fields:
    fs = _model.read_fields(path, ["inertial_number", "mu", "t"])
    sl = slice(fs["t"].size // 2, None)
    I_shear.append(float(np.nanmean(fs["inertial_number"][sl])))
    mu_shear.append(float(np.nanmean(fs["mu"][sl])))
Iv = np.concatenate([I_chute, I_shear])
muv = np.concatenate([mu_chute, mu_shear])
# weight: each shear run stands for as many points as the chute contributes per run
n_ch = max(int(np.isfinite(I_chute).sum()), 1)
sig = np.concatenate([np.ones(I_chute.size), np.full(len(I_shear), 1.0 / np.sqrt(n_ch))])
mu_fit = {"method": "none"}


def _mu_s_only(I, mu):
    """mu_s with the paper's mu_2 and I_0 (one-parameter least squares)."""
    ok = np.isfinite(I) & np.isfinite(mu) & (I > 0)
    x = 1.0 / (paper["I_0"] / I[ok] + 1.0)
    # mu = mu_s (1 - x) + mu_2 x  ->  linear in mu_s
    r = mu[ok] - paper["mu_2"] * x
    g = 1.0 - x
    mu_s = float(np.sum(g * r) / np.sum(g * g))
    resid = r - mu_s * g
    err = float(np.sqrt(np.sum(resid**2) / max(ok.sum() - 1, 1) / np.sum(g * g)))
    return mu_s, err


try:
    mu_s, mu_2, I_0, pcov = pp.fit_mu_I(Iv, muv, sigma=sig)
    err = np.sqrt(np.diag(pcov))
    rel = err / np.maximum(np.abs([mu_s, mu_2, I_0]), 1e-12)
    if not np.all(np.isfinite(err)) or mu_2 <= mu_s or mu_s < 0.05 or np.any(rel > 0.5) or mu_2 > 3:
        raise ValueError(f"degenerate fit mu_s={mu_s:.3g}+-{err[0]:.2g}, mu_2={mu_2:.3g}, I_0={I_0:.3g}")
    mu_fit = {"method": "mu_s + (mu_2 - mu_s)/(I_0/I + 1)", "mu_s": mu_s, "mu_s_err": err[0],
              "mu_2": mu_2, "mu_2_err": err[1], "I_0": I_0, "I_0_err": err[2]}
except (ValueError, RuntimeError) as e:
    print(f"mu(I) three-parameter fit not constrained ({e}); fitting mu_s with the paper's "
          "mu_2 and I_0", file=sys.stderr)
    mu_s, mu_s_err = _mu_s_only(Iv, muv)
    mu_fit = {"method": "mu_s fitted, mu_2 and I_0 from seed 000", "mu_s": mu_s,
              "mu_s_err": mu_s_err}
mu_fit["shear_points"] = {"I": I_shear, "mu": mu_shear}
mu_fit["I_range"] = [float(np.nanmin(Iv)), float(np.nanmax(Iv))] if np.isfinite(Iv).any() else None
mu_fit["points"] = {"I": Iv.tolist(), "mu": muv.tolist()}

# ---- S_r: best fit of the 1D model to the calibration chute's concentration history
gd, inertial, dbar = _model.flow_profiles(fc)
c_dem = np.stack([_model.fill_nan(c) for c in fc["c_large"]])
t_out = fc["t"] - fc["t"][0]
D_params = {"D_a": D_a, "D_b": D_b}


def misfit(log_sr):
    S, D = _model.coefficients(gd, inertial, dbar, {"S_r": 10**log_sr, **D_params})
    res = _model.solve_1d(fc["z"], c_dem[0], t_out, S, D, steps=P.steps)
    return float(np.mean((res.c - c_dem) ** 2))


grid = np.linspace(-3, 1, P.fit_points)
vals = np.array([misfit(g) for g in grid])
j = int(np.argmin(vals))
lo, hi = grid[max(j - 1, 0)], grid[min(j + 1, grid.size - 1)]
best = minimize_scalar(misfit, bounds=(lo, hi), method="bounded", options={"xatol": 1e-3})
x0, f0 = float(best.x), float(best.fun)
# uncertainty: misfit = sigma^2 (1 + ...); Delta chi^2 = 1 with chi^2 = N mse / mse_min
n_eff = c_dem.size
h = 0.05
curv = (misfit(x0 + h) - 2 * f0 + misfit(x0 - h)) / h**2  # d^2 mse / d(log10 S_r)^2
sig_log = np.sqrt(2 * f0 / (n_eff * curv)) if curv > 0 else np.inf
S_r = 10**x0
S_r_err = float(S_r * np.log(10) * sig_log)

calibrated = {"kappa": kappa, "kappa_err": kappa_err, "D_a": D_a, "D_a_err": D_a_err,
              "D_b": D_b, "D_b_err": D_b_err, "S_r": float(S_r), "S_r_err": S_r_err,
              "S_r_rms": float(np.sqrt(f0)), "mu_s": mu_fit.get("mu_s", paper["mu_s"]),
              "mu_s_err": mu_fit.get("mu_s_err", float("nan")),
              "mu_2": mu_fit.get("mu_2", paper["mu_2"]), "mu_2_err": mu_fit.get("mu_2_err", float("nan")),
              "I_0": mu_fit.get("I_0", paper["I_0"]), "I_0_err": mu_fit.get("I_0_err", float("nan")),
              "A": paper["A"]}
paper_set = {**paper, "S_r": paper["S_r"]}
out = {
    "selected": P.selected,
    "calibrated": {k: float(v) for k, v in calibrated.items()},
    "paper": {k: float(v) for k, v in paper_set.items()},
    "notes": {
        "kappa": "weighted mean of w_p gdot / (b_r I^(7/4)) (seed 001 eq. 3.9) over the shear sweep; "
                 "error inflated by sqrt(chi2/dof)",
        "D_z": "weighted fit D_z/(d_bar^2 gdot) = D_a I^-0.25 + D_b I^2 (seed 001 eq. 3.18)",
        "S_r": f"least-squares fit of the 1D model to {P.calibration_chute} "
               "(S = S_r d_bar |gdot|); error from the curvature of the misfit",
        "mu_I": mu_fit["method"] + f"; points: {P.calibration_chute} (steady half, interior "
                 "bins) and the shear sweep's steady states",
        "A": "NGF nonlocal amplitude: not calibrated (paper value)",
    },
    "shear_runs": rows,
    "mu_I_fit": mu_fit,
    "S_r_scan": {"log10_S_r": grid.tolist(), "mse": vals.tolist()},
    "provenance": provenance(stage="calibration", inputs={"shear": list(snakemake.input.shear),
                                                          "chutes": fields}),
}
write_text_atomic(snakemake.output[0], yaml.safe_dump(json.loads(json.dumps(out, default=float)),
                                                       sort_keys=False))
print(yaml.safe_dump(out["calibrated"]), file=sys.stderr)
