"""Figures of the calibration: drag vs I with the I^-7/4 line, D_z law, mu(I), S_r misfit."""

import json
import sys
from pathlib import Path

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import yaml  # noqa: E402

from segflow.h5io import write_text_atomic  # noqa: E402

sys.stderr = open(snakemake.log[0], "w")
out = Path(snakemake.output[0])
out.mkdir(parents=True, exist_ok=True)
cal = yaml.safe_load(Path(snakemake.input.calibration).read_text())
c, p = cal["calibrated"], cal["paper"]
rows = cal["shear_runs"]
dpi = snakemake.params.dpi
index = []
prov = {snakemake.input.calibration: {"created_utc": cal["provenance"]["created_utc"], "stage": "calibration"}}


def save(fig, name, title, caption):
    fig.tight_layout()
    fig.savefig(out / f"{name}.png", dpi=dpi)
    fig.savefig(out / f"{name}.svg")
    plt.close(fig)
    index.append({"file": f"{name}.png", "svg": f"{name}.svg", "title": title,
                  "caption": caption, "provenance": prov})


I = np.array([r["I"] for r in rows])
kap = np.array([r["kappa"] for r in rows])
kerr = np.array([r["kappa_err"] for r in rows])
Ig = np.geomspace(max(min(I.min(), 0.05) / 2, 1e-3), max(I.max(), 0.5) * 1.5, 50)
phi = np.array([json.loads(Path(m).read_text())["drag"]["phi"] for m in snakemake.input.shear])
fig, ax = plt.subplots(1, 3, figsize=(12, 3.4))
# drag c/gdot = 1/(kappa I^7/4) (Bancroft & Johnson 2021 eq. 3.9); measured: 1/(kappa_i I_i^7/4)
with np.errstate(divide="ignore", invalid="ignore"):
    ax[0].errorbar(I, 1 / (kap * I**1.75), yerr=kerr / kap**2 / I**1.75, fmt="o",
                   label="DEM shear cell")
fm = cal.get("formatted", {})
ax[0].plot(Ig, 1 / (c["kappa"] * Ig**1.75), "-",
           label=f"calibrated κ = {fm.get('kappa', format(c['kappa'], '.3g'))}")
ax[0].plot(Ig, 1 / (p["kappa"] * Ig**1.75), "--", label=f"paper κ = {p['kappa']:.3g} (I^−7/4)")
ax[0].set(xscale="log", yscale="log", xlabel="inertial number I",
          ylabel="drag c / γ̇ = b_r / (w_p γ̇)")
ax[0].xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
ax[0].legend(fontsize=7)
band = (p["kappa"] - p.get("kappa_err", 0.03), p["kappa"] + p.get("kappa_err", 0.03))
for a, x, lab in ((ax[1], I, "inertial number I"), (ax[2], phi, "solid fraction Φ")):
    a.axhspan(*band, color="C2", alpha=0.2, label="Bancroft & Johnson 2021: 0.17 ± 0.03")
    a.errorbar(x, kap, yerr=kerr, fmt="o", label="DEM runs")
    a.axhline(c["kappa"], color="C1", label="calibrated (combined)")
    a.axhspan(c["kappa"] - c["kappa_err"], c["kappa"] + c["kappa_err"], color="C1", alpha=0.2)
    a.set(xlabel=lab, ylabel="κ = w_p γ̇ / (b_r I^1.75)")
ax[1].axvline(0.5, color="0.5", ls=":", lw=0.8)
ax[1].legend(fontsize=7)
save(fig, "drag", "Drag and κ against I and Φ",
     "Shear-cell drag with the I^−7/4 law (Bancroft & Johnson 2021 eq. 3.9), and κ of each run "
     "against the inertial number and the solid fraction, with the paper's band.")
fig, ax = plt.subplots(figsize=(4.6, 3.4))
ax.errorbar(I, [r["Dz_scaled"] for r in rows], yerr=[r["Dz_scaled_err"] for r in rows], fmt="o", label="DEM")
for s, ls, lab in ((c, "-", "calibrated"), (p, "--", "paper")):
    ax.plot(Ig, s["D_a"] * Ig**-0.25 + s["D_b"] * Ig**2, ls, label=lab)
ax.set(xscale="log", xlabel="inertial number I", ylabel="D_z / (d̄² γ̇)")
ax.legend(fontsize=8)
save(fig, "diffusivity", "Diffusivity law", "D_z/(d̄² γ̇) against I and the law D_a I^−1/4 + D_b I² (Bancroft & Johnson 2021 eq. 3.18).")
pts = cal["mu_I_fit"]["points"]
shear_pts = cal["mu_I_fit"].get("shear_points", {"I": [], "mu": []})
n_chute = len(pts["I"]) - len(shear_pts["I"])
fig, ax = plt.subplots(figsize=(4.6, 3.4))
ax.plot(pts["I"][:n_chute], pts["mu"][:n_chute], ".", alpha=0.6, label="DEM chute bins")
ax.plot(shear_pts["I"], shear_pts["mu"], "s", ms=6, label="DEM shear cells")
Ii = np.linspace(1e-3, max(np.nanmax(pts["I"]) if pts["I"] else 0.5, 0.1) * 1.2, 60)
for s, ls, lab in ((c, "-", "calibrated"), (p, "--", "paper")):
    ax.plot(Ii, s["mu_s"] + (s["mu_2"] - s["mu_s"]) / (s["I_0"] / Ii + 1), ls, label=lab)
ax.set(xlabel="inertial number I", ylabel="stress ratio μ = |τ|/p")
ax.legend(fontsize=8)
save(fig, "mu_I", "mu(I)", f"Local friction vs inertial number; fit: {cal['mu_I_fit']['method']}.")
sc = cal["S_r_scan"]
fig, ax = plt.subplots(figsize=(4.6, 3.4))
ax.plot(10 ** np.asarray(sc["log10_S_r"]), np.sqrt(sc["mse"]), "o-", ms=3)
ax.axvline(c["S_r"], color="C1")
ax.set(xscale="log", xlabel="segregation rate constant S_r (S = S_r d̄ |γ̇|)",
       ylabel="RMS concentration misfit")
save(fig, "S_r", "Segregation-rate fit", "Misfit of the 1D model to the calibration chute against S_r.")
write_text_atomic(out / "figures.json", json.dumps(index, indent=1))
