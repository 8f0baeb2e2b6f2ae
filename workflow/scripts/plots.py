"""Figures of one case (PNG) and their index with captions and provenance (figures.json)."""

import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

sys.path.append(str(Path(snakemake.scriptdir)))
import _model  # noqa: E402

from segflow.h5io import read_provenance, write_text_atomic  # noqa: E402

sys.stderr = open(snakemake.log[0], "w")
out = Path(snakemake.output[0])
out.mkdir(parents=True, exist_ok=True)
cell = snakemake.params.cell  # {"kind": ..., "dimension": ...}
dpi = snakemake.params.dpi
inp = snakemake.input
index = []


def save(fig, name, title, caption, sources):
    if fig.get_layout_engine() is None:
        fig.tight_layout()
    fig.savefig(out / f"{name}.png", dpi=dpi)
    plt.close(fig)
    prov = {}
    for s in sources:
        try:
            p = read_provenance(s)
            prov[s] = {"created_utc": p.get("created_utc"), "stage": p.get("stage"),
                       "git": p.get("software", {}).get("segflow_git_commit")}
        except (OSError, KeyError):
            prov[s] = {"file": s}
    index.append({"file": f"{name}.png", "title": title, "caption": caption, "provenance": prov})


f = _model.read_fields(inp.fields)
meas = json.loads(Path(inp.measurements).read_text())
t = f["t"]
if cell["kind"] == "chute":
    import h5py

    with h5py.File(inp.continuum) as fh:
        cc, v_ngf, which = fh["c"][()], fh["velocity"][()], str(fh.attrs["parameters"])
    z, cd = f["z"], f["c_large"]
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.4), sharey=True, layout="constrained")
    for a, c, lab in ((ax[0], cd, "DEM"), (ax[1], cc, f"continuum ({which})")):
        m = a.contourf(t, z, np.nan_to_num(c).T, levels=np.linspace(0, 1, 11), cmap="viridis")
        a.set(xlabel="t", title=lab)
    ax[0].set_ylabel("depth coordinate z")
    fig.colorbar(m, ax=ax, label="c_large")
    save(fig, "spacetime", "Space-time concentration",
         "Large-grain concentration c(z, t): DEM (left) and continuum (right) from the DEM's first window.",
         [inp.fields, inp.continuum])
    fig, ax = plt.subplots(figsize=(4.6, 3.6))
    ks = np.unique(np.linspace(0, t.size - 1, snakemake.params.sample_times).astype(int))
    for k, col in zip(ks, plt.cm.plasma(np.linspace(0, 0.85, ks.size))):
        ax.plot(cd[k], z, "o", color=col, ms=4, label=f"DEM t={t[k] - t[0]:.3g}")
        ax.plot(cc[k], z, "-", color=col)
    ax.set(xlabel="c_large", ylabel="z", xlim=(-0.02, 1.02))
    ax.legend(fontsize=7)
    save(fig, "profiles", "Concentration profiles", "DEM (symbols) and continuum (lines) at sample times.",
         [inp.fields, inp.continuum])
    fig, ax = plt.subplots(figsize=(4.6, 3.6))
    ax.plot(f["velocity"][-1][:, 0], z, "o", label="DEM (last window)")
    ax.plot(v_ngf, z, "-", label=f"NGF ({which})")
    ax.set(xlabel="downslope velocity", ylabel="z")
    ax.legend(fontsize=8)
    save(fig, "velocity", "Velocity profile", "Steady downslope velocity: DEM and NGF inclined plane.",
         [inp.fields, inp.continuum])
    cmp_ = json.loads(Path(inp.comparison).read_text())
    seg = meas["segregation"]
    fig, ax = plt.subplots(1, 2, figsize=(8.4, 3.2))
    ax[0].plot(seg["t"], seg["alpha"], "o-", ms=3)
    ax[0].set(xlabel="t", ylabel="alpha (seed 003 eq. 5)", ylim=(-0.05, 1.05), title="degree of segregation")
    ax[1].plot(cmp_["t"], cmp_["com_dem"], "o", label="DEM")
    ax[1].plot(cmp_["t"], cmp_["com_continuum"], "-", label="continuum")
    ax[1].set(xlabel="t", ylabel="large-grain centre of mass", title="centre-of-mass trajectory")
    ax[1].legend(fontsize=8)
    save(fig, "alpha", "Degree of segregation", "alpha(t) of the DEM; large-grain centre of mass, DEM vs continuum.",
         [inp.fields, inp.continuum])
    if cell["dimension"] == 2 and "intrinsic_q_over_p" in f:
        fig, ax = plt.subplots(figsize=(4.6, 3.6))
        half = slice(t.size // 2, None)
        for s, name in enumerate(("small", "large")):
            ax.plot(f["c_large"][half].ravel(), f["intrinsic_q_over_p"][s][half].ravel(), ".", label=name)
        ax.set(xlabel="local large fraction c_large", ylabel="q/p per phase (seed 004)")
        ax.legend(fontsize=8)
        save(fig, "partial_stress", "Partial-stress ratios",
             "Intrinsic q/p of each phase against the local large fraction (steady half).", [inp.fields])
elif cell["kind"] == "annular":
    import h5py

    with h5py.File(inp.continuum) as fh:
        cc, which = fh["c"][()], str(fh.attrs["parameters"])
    r, z = f["r"], f["z"]
    fig, ax = plt.subplots(1, 3, figsize=(11, 3.3), sharey=True, layout="constrained")
    panels = ((f["c_large"][0], "DEM, first window"), (f["c_large"][-1], "DEM, last window"),
              (cc[-1], f"continuum ({which}), last"))
    for a, (c, lab) in zip(ax, panels):
        m = a.pcolormesh(r, z, np.nan_to_num(c).T, vmin=0, vmax=1, shading="nearest")
        a.set(xlabel="r", title=lab)
    ax[0].set_ylabel("z")
    fig.colorbar(m, ax=ax, label="c_large")
    save(fig, "field_rz", "Concentration field (r, z)", "c_large(r, z): DEM at start and end, continuum column model at the end.",
         [inp.fields, inp.continuum])
    with h5py.File(inp.continuum) as fh:
        om_ngf = fh["omega"][()] if "omega" in fh else None
    if om_ngf is not None:
        fig, ax = plt.subplots(figsize=(4.6, 3.4))
        phi_last = np.nan_to_num(f["phi"][-1])
        bed = phi_last > 0.5 * phi_last.max()
        for k in sorted({0, z.size // 2}):
            if bed[:, k].any():
                sel = bed[:, k]
                ax.plot(r[sel], (r * f["omega"][-1][:, k])[sel], "o", ms=4,
                        label=f"DEM, z = {z[k]:.1f}")
                ax.plot(r, r * om_ngf[:, k], "-", label=f"NGF ({which}), z = {z[k]:.1f}")
        ax.set(xlabel="r", ylabel="v_theta")
        ax.legend(fontsize=7)
        save(fig, "velocity", "Azimuthal velocity", "v_theta(r) at two heights: DEM (last "
             "window) and steady axisymmetric NGF (no slip at the turning inner wall).",
             [inp.fields, inp.continuum])
    seg = meas["segregation"]
    fig, ax = plt.subplots(figsize=(4.6, 3.4))
    # a mixed start has coinciding centres of mass, so alpha (seed 003 eq. 5) is ill-defined:
    # show the centre-of-mass separation of the species instead
    sep = np.asarray(seg["z_com_large"]) - np.asarray(seg["z_com_small"])
    ax.plot(seg["t"], sep, "o-", ms=3)
    ax.set(xlabel="t", ylabel="z_com(large) - z_com(small)")
    save(fig, "segregation", "Centre-of-mass separation",
         "Height of the large grains' centre of mass above the small grains' (annular DEM run).",
         [inp.fields])
else:  # shear cell
    d = meas["diffusivity"]
    fig, ax = plt.subplots(figsize=(4.6, 3.4))
    if d.get("msd_z") is not None:
        ax.plot(d["lag_times"], d["msd_z"], "o-", ms=3, label="MSD_z")
        ax.plot(d["lag_times"], 2 * d["D_z"] * np.asarray(d["lag_times"]), "--", label="2 D_z t")
    ax.set(xlabel="lag time", ylabel="<dz^2>", title=f"I = {meas['drag']['I']:.3f}")
    ax.legend(fontsize=8)
    save(fig, "msd", "Mean-squared displacement", "Depth-wise MSD (drift removed) and the fitted 2 D_z t.",
         [inp.fields])
write_text_atomic(out / "figures.json", json.dumps(index, indent=1))
