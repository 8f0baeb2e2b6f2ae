"""Benchmark of segflow's post-processing on one core (docs/performance.md).

One frame of 20,000 bidisperse grains and 60,000 contacts in a Lees-Edwards (tilted) box is
written as LAMMPS text dumps (the data contract's columns), then:

* parsing: native streaming reader vs MDAnalysis ``DumpReader`` on the same particle dump;
* coarse-graining the whole field set (concentration, velocity, kinetic and contact stress,
  both species, partial and intrinsic stresses, 64 depth bins, Gaussian w = d_small):
  frames per second;
* the same deposition written as a naive per-particle / per-contact Python loop (run on a
  subset and scaled linearly — its cost is linear in the number of items — after checking
  that it gives the same numbers as the vectorised code on that subset);
* peak memory of the coarse-graining of one frame (tracemalloc);
* boundary-corrected coarse-graining (mirror kernel at walls, kinetic stress about the local
  velocity at each grain: two passes over the grains) against the coarse-graining before it
  (truncated kernel, kinetic stress from one pass of ``sum m v v``; kept below as
  ``legacy_profile``), per frame, on the same frame made wall-bounded (walls at both z
  faces) and on the Lees-Edwards frame; and the (r, z) grid with and without walls.

Wall times depend on what else runs on the machine; CPU times (``process_time``) and the
1-minute load average are reported too.

Run:  .venv/bin/python benchmarks/bench_postprocess.py [--json out.json]
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse
import json
import math
import tempfile
import time
import tracemalloc
import warnings
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

import postprocess as pp
from postprocess.coarse import (
    _SYM,
    Axis,
    ProfileDeposit,
    _deposit,
    _matrix,
    band,
    band_dense,
    half_contacts,
    make_axis,
)
from postprocess.fields import derive
from postprocess.kernels import Kernel

N_GRAINS, N_CONTACTS, N_BINS, WIDTH = 20_000, 60_000, 64, 1.0


def build_case(folder: Path, n_frames: int = 2, seed: int = 7) -> None:
    rng = np.random.default_rng(seed)
    n_large = N_GRAINS * 3 // 10
    types = np.r_[np.ones(N_GRAINS - n_large, int), np.full(n_large, 2)]
    diam = np.where(types == 1, 1.0, 1.5)
    L = (np.sum(np.pi / 6 * diam**3) / 0.55) ** (1 / 3)
    tilt = 0.3 * L
    h = np.array([[L, 0, tilt], [0, L, 0], [0, 0, L]])
    case = {
        "engine": {"name": "lammps"},
        "species": [{"type": 1, "name": "small", "diameter": 1.0, "density": 1.0},
                    {"type": 2, "name": "large", "diameter": 1.5, "density": 1.0}],
        "cell": "shear_cell", "dimension": 3, "units": "lj", "timestep": 1e-4,
        "gravity": [0, 0, 0], "shear_rate": 0.5, "flow_axis": "x", "depth_axis": "z"}
    (folder / "case.json").write_text(json.dumps(case))
    cols = ("id type radius mass x y z ix iy iz xu yu zu vx vy vz omegax omegay omegaz "
            "fx fy fz")
    with open(folder / "particles.dump", "w") as fp, open(folder / "contacts.dump", "w") as fc:
        for k in range(n_frames):
            s = rng.uniform(0, 1, (N_GRAINS, 3))
            x = s @ h.T
            img = rng.integers(-2, 3, (N_GRAINS, 3))
            xu = x + img @ h.T
            v = rng.normal(0, 0.3, (N_GRAINS, 3))
            v[:, 0] += 0.5 * (x[:, 2] - L / 2)
            r = diam / 2
            m = np.pi / 6 * diam**3
            data = np.column_stack([np.arange(1, N_GRAINS + 1), types, r, m, x, img, xu, v,
                                    rng.normal(size=(N_GRAINS, 6))])
            bounds = (f"{min(0, tilt):.16e} {L + max(0, tilt):.16e} 0.0\n"
                      f"0.0 {L:.16e} {tilt:.16e}\n0.0 {L:.16e} 0.0\n")
            fp.write(f"ITEM: TIMESTEP\n{k * 1000}\nITEM: NUMBER OF ATOMS\n{N_GRAINS}\n"
                     f"ITEM: BOX BOUNDS xy xz yz pp pp pp\n{bounds}ITEM: ATOMS {cols}\n")
            np.savetxt(fp, data, fmt="%d %d" + " %g" * 2 + " %g %g %g %d %d %d"
                       + " %g" * 12)
            # contacts: the nearest pairs (minimum image through a periodic KD-tree on s)
            tree = cKDTree(s, boxsize=1.0)
            pairs = tree.query_pairs(1.45 / L, output_type="ndarray")[:N_CONTACTS]
            i, j = pairs[:, 0], pairs[:, 1]
            ds = s[i] - s[j]
            ds -= np.rint(ds)
            b = ds @ h.T
            fn = b * rng.uniform(0.5, 2.0, (len(i), 1))
            ft = rng.normal(0, 0.2, (len(i), 3))
            cd = np.column_stack([i + 1, j + 1, fn, ft, b])
            fc.write(f"ITEM: TIMESTEP\n{k * 1000}\nITEM: NUMBER OF ENTRIES\n{len(i)}\n"
                     f"ITEM: BOX BOUNDS xy xz yz pp pp pp\n{bounds}"
                     "ITEM: ENTRIES id1 id2 fnx fny fnz ftx fty ftz bx by bz\n")
            np.savetxt(fc, cd, fmt="%d %d" + " %g" * 9)


def coarse_grain(frame: pp.Frame, case: pp.CaseData, walls=None) -> dict[str, np.ndarray]:
    axis = make_axis(frame.box, 2, nbins=N_BINS, walls=walls)
    dep = ProfileDeposit(axis, 2, Kernel("gaussian", WIDTH), len(case.flowing)).compute(frame)
    ext = {k: getattr(dep, k) for k in ("mass", "volume", "number", "vol_diam", "momentum",
                                        "kinetic", "contact")}
    return derive(ext, dim=3, f=0, g=2)


def legacy_profile(frame: pp.Frame, case: pp.CaseData) -> dict[str, np.ndarray]:
    """The depth-profile coarse-graining without the boundary correction (the reference this
    benchmark times against): kernel truncated at the grid ends, kinetic stress
    ``sum m v v phi - rho V V`` from one pass."""
    box, nsp = frame.box, len(case.flowing)
    e = make_axis(box, 2, nbins=N_BINS).edges
    ax = Axis(edges=e, period=box.lengths[2] if box.periodic[2] else None)
    kern, nb = Kernel("gaussian", WIDTH), ax.n
    norm = 1.0 / (box.cross_section(2) * ax.widths)
    flow = np.flatnonzero(frame.species >= 0)
    sp, m, v = frame.species[flow], frame.mass[flow], frame.v[flow]
    vol = frame.volume[flow]
    cols = [m, vol, np.ones_like(m), vol * 2 * frame.radius[flow]]
    cols += [m * v[:, a] for a in range(3)] + [m * v[:, a] * v[:, b] for a, b in _SYM]
    dv = box.image_velocity[2]
    le = bool(np.any(dv != 0))
    vals, mv = np.column_stack(cols), np.column_stack([m, m[:, None] * v])
    size = nsp * nb
    dep, p1, p2 = np.zeros((size, vals.shape[1])), np.zeros((size, 4)), np.zeros(size)
    xk = frame.x[flow, 2]
    for start in range(0, xk.size, 8192):           # one pass, as _deposit did
        sl = slice(start, start + 8192)
        b, img, w = band_dense(ax, kern, xk[sl])
        rows = (sp[sl] * nb)[:, None] + b
        dep += _matrix(rows, w, size) @ vals[sl]
        if le and np.any(img):
            p1 += _matrix(rows, w * img, size) @ mv[sl]
            p2 += _matrix(rows, w * img * img, size) @ m[sl]
    dep = dep.reshape(nsp, nb, -1) * norm[None, :, None]
    mom, sec = dep[..., 4:7], dep[..., 7:].copy()
    if le:
        p1 = p1.reshape(nsp, nb, 4) * norm[None, :, None]
        p2 = p2.reshape(nsp, nb) * norm[None, :]
        mom = mom + p1[..., :1] * dv
        for n_c, (a, b) in enumerate(_SYM):
            sec[..., n_c] += (dv[b] * p1[..., 1 + a] + dv[a] * p1[..., 1 + b]
                              + dv[a] * dv[b] * p2)
    rho = dep[..., 0]
    V = np.nan_to_num(mom.sum(0) / rho.sum(0)[:, None])
    kin = np.empty((nsp, nb, 3, 3))
    for n_c, (a, b) in enumerate(_SYM):
        kin[..., a, b] = kin[..., b, a] = (sec[..., n_c] - mom[..., a] * V[:, b]
                                           - V[:, a] * mom[..., b] + rho * V[:, a] * V[:, b])
    hc = half_contacts(frame, nsp)
    group = hc.species * (nsp + 1) + hc.partner
    fa = (hc.force[:, :, None] * hc.arm[:, None, :]).reshape(-1, 9)
    con, _ = _deposit(ax, kern, hc.center[:, 2], hc.arm[:, 2], group * nb, fa,
                      nsp * (nsp + 1) * nb)
    ext = {"mass": rho, "volume": dep[..., 1], "number": dep[..., 2],
           "vol_diam": dep[..., 3], "momentum": mom, "kinetic": kin,
           "contact": con.reshape(nsp, nsp + 1, nb, 3, 3) * norm[None, None, :, None, None]}
    return derive(ext, dim=3, f=0, g=2)


def walled(frame: pp.Frame) -> pp.Frame:
    """The frame in an orthogonal box with flat walls at both z faces (no z periodicity)."""
    box = pp.Box(lo=frame.box.lo.copy(), lengths=frame.box.lengths.copy(),
                 periodic=(True, True, False))
    return pp.Frame(step=frame.step, time=frame.time, box=box, ids=frame.ids,
                    types=frame.types, species=frame.species, radius=frame.radius,
                    mass=frame.mass, x=box.wrap(frame.x), xu=frame.xu, v=frame.v,
                    contacts=frame.contacts)


def timed(fn, *args, reps: int = 5, **kw) -> float:
    """CPU seconds per call (``process_time``: robust to other load on the machine)."""
    fn(*args, **kw)                                  # warm-up
    t0 = time.process_time()
    for _ in range(reps):
        fn(*args, **kw)
    return (time.process_time() - t0) / reps


def naive_deposit(frame: pp.Frame, n_part: int, n_half: int) -> dict[str, np.ndarray]:
    """The same deposition as ProfileDeposit, one particle / half contact at a time."""
    kern = Kernel("gaussian", WIDTH)
    axis = make_axis(frame.box, 2, nbins=N_BINS)
    e, L, nb = axis.edges, axis.period, axis.n
    dz = e[1] - e[0]
    area = frame.box.cross_section(2)
    c, s2, a_n = kern.cutoff, math.sqrt(2) * WIDTH, math.erf(3 / math.sqrt(2))
    ec = math.exp(-4.5)
    dv = frame.box.image_velocity[2]

    def F(x):
        x = max(-c, min(c, x))
        return 0.5 * (1 + math.erf(x / s2) / a_n)

    def G(x):
        if x >= c:
            return x
        if x <= -c:
            return 0.0
        inner = x * math.erf(x / s2) + s2 / math.sqrt(math.pi) * (math.exp(-(x / s2) ** 2) - ec)
        return 0.5 * x + 0.5 * inner / a_n

    mass = np.zeros((2, nb))
    mom = np.zeros((2, nb, 3))
    sec = np.zeros((2, nb, 3, 3))
    con = np.zeros((2, 3, nb, 3, 3))
    for p in range(n_part):
        z = frame.x[p, 2]
        sp = frame.species[p]
        g0 = math.floor((z - c - e[0]) / dz)
        for g in range(g0, g0 + int(2 * c / dz) + 3):
            q, b = divmod(g, nb)
            lo, hi = e[0] + g * dz, e[0] + (g + 1) * dz
            w = F(hi - z) - F(lo - z)
            if w == 0.0:
                continue
            v = frame.v[p] - q * dv
            mass[sp, b] += w * frame.mass[p]
            for a in range(3):
                mom[sp, b, a] += w * frame.mass[p] * v[a]
                for bb in range(3):
                    sec[sp, b, a, bb] += w * frame.mass[p] * v[a] * v[bb]
    hc = half_contacts(frame, 2)
    for h in range(n_half):
        z, az = hc.center[h, 2], hc.arm[h, 2]
        g0 = math.floor((min(z, z - az) - c - e[0]) / dz)
        for g in range(g0, g0 + int((2 * c + abs(az)) / dz) + 3):
            b = g % nb
            lo, hi = e[0] + g * dz, e[0] + (g + 1) * dz
            if abs(az) < 1e-6 * WIDTH:
                w = F(hi - z + az / 2) - F(lo - z + az / 2)
            else:
                w = ((G(hi - z + az) - G(hi - z)) - (G(lo - z + az) - G(lo - z))) / az
            if w == 0.0:
                continue
            for a in range(3):
                for bb in range(3):
                    con[hc.species[h], hc.partner[h], b, a, bb] += (
                        w * hc.force[h, a] * hc.arm[h, bb])
    norm = 1.0 / (area * dz)
    del L
    return {"mass": mass * norm, "momentum": mom * norm, "second": sec * norm,
            "contact": con * norm}


def annular_frame(rng: np.random.Generator, n: int = 20_000) -> pp.Frame:
    """20,000 grains between cylinders r = 6 and 18, 12 high, turning (no contacts)."""
    r = np.sqrt(rng.uniform(6.5**2, 17.5**2, n))
    th = rng.uniform(0, 2 * np.pi, n)
    x = np.c_[20 + r * np.cos(th), 20 + r * np.sin(th), rng.uniform(0.5, 11.5, n)]
    v = np.c_[-0.1 * (x[:, 1] - 20), 0.1 * (x[:, 0] - 20), np.zeros(n)]
    v += rng.normal(0, 0.05, v.shape)
    types = rng.integers(1, 3, n)
    radius = np.where(types == 1, 0.5, 0.75)
    box = pp.Box(lo=np.zeros(3), lengths=np.array([40.0, 40.0, 12.0]),
                 periodic=(False, False, False))
    return pp.Frame(step=0, time=0.0, box=box, ids=np.arange(1, n + 1), types=types,
                    species=types - 1, radius=radius, mass=4 / 3 * np.pi * radius**3, x=x,
                    xu=x, v=v)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path, help="write the numbers here too")
    ap.add_argument("--naive-fraction", type=float, default=0.05,
                    help="fraction of grains/contacts the naive loop runs on (scaled up)")
    args = ap.parse_args()
    out: dict[str, float | int | str] = {"n_grains": N_GRAINS, "n_contacts": N_CONTACTS,
                                         "n_bins": N_BINS, "kernel_width": WIDTH}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        build_case(folder)
        out["dump_MB"] = round(((folder / "particles.dump").stat().st_size
                                + (folder / "contacts.dump").stat().st_size) / 2**20, 1)
        case = pp.read_case(folder)
        # ---- parsing
        t0 = time.perf_counter()
        frames = list(pp.iter_frames(case))
        t_native = (time.perf_counter() - t0) / len(frames)
        t0 = time.perf_counter()
        n = sum(1 for _ in pp.iter_frames(case, contacts=False))
        t_native_p = (time.perf_counter() - t0) / n
        from MDAnalysis.coordinates.LAMMPS import DumpReader

        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            rdr = DumpReader(str(folder / "particles.dump"),
                             lammps_coordinate_convention="unwrapped",
                             additional_columns=["type", "radius", "x", "y", "z", "omegax",
                                                 "omegay", "omegaz"])
            nm = 0
            for ts in rdr:
                _ = ts.positions.sum()
                nm += 1
            rdr.close()
        t_mda = (time.perf_counter() - t0) / nm
        t0 = time.perf_counter()
        nm2 = sum(1 for _ in pp.iter_frames(case, contacts=False, reader="mdanalysis"))
        t_mda_frames = (time.perf_counter() - t0) / nm2
        out |= {"parse_native_particles_s": t_native_p, "parse_native_with_contacts_s": t_native,
                "parse_mdanalysis_particles_s": t_mda,
                "parse_mdanalysis_frames_s": t_mda_frames,
                "parse_speedup_vs_mdanalysis": t_mda / t_native_p}
        fr = frames[0]
        out["n_contacts_read"] = len(fr.contacts)
        # ---- coarse-graining
        coarse_grain(fr, case)                       # warm-up
        reps = 5
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(reps):
            coarse_grain(fr, case)
        t_cg = (time.perf_counter() - t0) / reps
        c_cg = (time.process_time() - c0) / reps
        out |= {"coarse_grain_s_per_frame": t_cg, "coarse_grain_frames_per_s": 1 / t_cg,
                "coarse_grain_cpu_s_per_frame": c_cg}
        tracemalloc.start()
        coarse_grain(fr, case)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        out["coarse_grain_peak_MB"] = round(peak / 2**20, 1)
        # ---- naive loop on a subset, checked against the vectorised deposit, scaled up
        frac = args.naive_fraction
        n_part = int(N_GRAINS * frac)
        hc = half_contacts(fr, 2)
        n_half = int(hc.center.shape[0] * frac)
        t0, c0 = time.perf_counter(), time.process_time()
        naive = naive_deposit(fr, n_part, n_half)
        t_naive = (time.perf_counter() - t0) / frac
        c_naive = (time.process_time() - c0) / frac
        sub = pp.Frame(step=fr.step, time=fr.time, box=fr.box, ids=fr.ids, types=fr.types,
                       species=np.where(np.arange(fr.n) < n_part, fr.species, -1),
                       radius=fr.radius, mass=fr.mass, x=fr.x, xu=fr.xu, v=fr.v)
        axis = make_axis(fr.box, 2, nbins=N_BINS)
        ref = ProfileDeposit(axis, 2, Kernel("gaussian", WIDTH), 2).compute(sub)
        err = max(float(np.max(np.abs(naive[k] - getattr(ref, k))))
                  / max(float(np.max(np.abs(getattr(ref, k)))), 1e-300)
                  for k in ("mass", "momentum"))
        # contact part: the first n_half half contacts through the vectorised band()
        it, b, _, w = band(axis, Kernel("gaussian", WIDTH), hc.center[:n_half, 2],
                           hc.arm[:n_half, 2])
        flat = (hc.species[it] * 3 + hc.partner[it]) * N_BINS + b
        norm = 1.0 / (fr.box.cross_section(2) * axis.widths[0])
        vec = np.zeros((2 * 3 * N_BINS, 3, 3))
        for a in range(3):
            for c in range(3):
                vec[:, a, c] = np.bincount(flat, weights=w * hc.force[it, a] * hc.arm[it, c],
                                           minlength=vec.shape[0]) * norm
        vec = vec.reshape(2, 3, N_BINS, 3, 3)
        err = max(err, float(np.max(np.abs(naive["contact"] - vec)) / np.max(np.abs(vec))))
        out |= {"naive_loop_s_per_frame_extrapolated": t_naive,
                "naive_fraction": frac, "naive_vs_vectorised_max_rel_diff": err,
                "speedup_vs_naive_loop": t_naive / t_cg,
                "speedup_vs_naive_loop_cpu": c_naive / c_cg}
        # ---- boundary-corrected coarse-graining against the one before it (same frames)
        fw = walled(fr)
        new_le, old_le = timed(coarse_grain, fr, case), timed(legacy_profile, fr, case)
        new_w = timed(coarse_grain, fw, case, walls=(True, True))
        old_w = timed(legacy_profile, fw, case)
        ref_w = legacy_profile(fw, case)
        got_w = coarse_grain(fw, case, walls=(True, True))
        got_le = coarse_grain(fr, case)
        ref_le = legacy_profile(fr, case)
        out |= {"cg_walls_cpu_s_per_frame": new_w, "cg_walls_legacy_cpu_s_per_frame": old_w,
                "cg_walls_ratio_to_legacy": new_w / old_w,
                "cg_lees_edwards_cpu_s_per_frame": new_le,
                "cg_lees_edwards_legacy_cpu_s_per_frame":
                old_le, "cg_lees_edwards_ratio_to_legacy": new_le / old_le,
                # what changed: mass captured at the walls, kinetic stress of the mean shear
                "walls_mass_captured": float(np.sum(got_w["density"]) / np.sum(
                    fw.mass) * fw.box.cross_section(2) * fw.box.lengths[2] / N_BINS),
                "walls_mass_captured_legacy": float(np.sum(ref_w["density"]) / np.sum(
                    fw.mass) * fw.box.cross_section(2) * fw.box.lengths[2] / N_BINS),
                "kinetic_xx_ratio_legacy_to_new": float(
                    np.mean(ref_le["stress_kinetic"][:, 0, 0])
                    / np.mean(got_le["stress_kinetic"][:, 0, 0]))}
        ann = annular_frame(np.random.default_rng(3))
        kw = {"nr": 10, "nz": 10, "r_range": (6.0, 18.0), "z_range": (0.0, 12.0)}
        acase = pp.CaseData.synthetic([pp.Species(1, "small", 1.0, 1.0),
                                       pp.Species(2, "large", 1.5, 1.0)])
        t_aw = timed(pp.annular_fields, case=acase, frames_iter=[ann], reps=3, **kw)
        t_ao = timed(pp.annular_fields, case=acase, frames_iter=[ann], reps=3,
                     walls={"r": (False, False), "z": (False, False)}, **kw)
        out |= {"annular_walls_cpu_s_per_frame": t_aw, "annular_open_cpu_s_per_frame": t_ao,
                "annular_walls_ratio_to_open": t_aw / t_ao}
        out["load_average_1min"] = os.getloadavg()[0]
    for k, v in out.items():
        print(f"{k:40s} {v:.4g}" if isinstance(v, float) else f"{k:40s} {v}")
    if args.json:
        args.json.write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
