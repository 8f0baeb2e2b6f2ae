"""The same cells on LAMMPS and LIGGGHTS: a dense 3D chute and the annular cell.

* Chute: both engines start from one settled packing (``tests/data/liggghts/
  chute_settled.data``, poured on LAMMPS by ``make_chute_settled.py``) tilted to 28 deg, where
  this 8 d deep bed flows steadily (at 25 deg it sits near arrest: after each engine poured
  its own bed, chaotically different, the LAMMPS one crept at 0.03 m/s and the LIGGGHTS one
  flowed at 0.3 m/s). Seeded repeats perturb the grain
  velocities (1 % of sqrt(g d), the same numbers for both engines); the steady mean velocity,
  the bulk solid fraction and the velocity profile must agree within 3 standard errors of the
  run-to-run scatter measured on each engine. From one state the engines stay together until
  chaos parts them: the bed at rest gives the same contact forces frame by frame (the weight
  on the base to 1e-3), the tilted bed's kinetic energy agrees to 3 digits for 0.05 s.
* Annular cell: the decay of v_theta from the turning inner wall on LIGGGHTS follows LAMMPS's.
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

import postprocess
from segflow.case import derive, load_case
from segflow.engines import liggghts
from segflow.engines.lammps import engine_command, engine_env
from segflow.presets import preset
from segflow.render import base_context, render_case

pytestmark = pytest.mark.requires("liggghts")

DATA = Path(__file__).parent / "data" / "liggghts"
SETTLED = DATA / "chute_settled.data"

ANGLE = 28.0
DURATION = 1.6       # s of flow from the settled bed
STEADY_FROM = 1.0    # s: start of the averaging window (KE flat from ~0.9 s)
SEEDS = (1, 2, 3)


def _hertz_case(base: str, engine: str, **over: object) -> object:
    spec = preset(base, engine=engine, **over)
    case = load_case(spec)
    spec["run"]["timestep"] = derive(case).contact_time / 25.0
    return load_case(spec)


def chute_case(engine: str) -> object:
    """The reduced seed-003-like chute: 5/10 mm grains, Hertz E = 5 MPa, no tangential damping."""
    return _hertz_case(
        "chute-dem-segregation-reduced", engine, contact={"tangential_damping": 0.0},
        cell={"angle_deg": ANGLE}, run={"settle_time": 0.0, "duration": DURATION},
        output={"dump_interval": 0.05, "thermo_interval": 0.01})


def perturbed_data(seed: int) -> str:
    """The settled packing with seeded velocity noise on the flowing grains (Velocities)."""
    text = SETTLED.read_text()
    head, rest = text.split("Atoms # sphere", 1)
    atoms = rest.split("Velocities")[0].strip().splitlines()
    rng = np.random.default_rng(seed)
    scale = 0.01 * math.sqrt(9.81 * 0.005)
    lines = ["", "Velocities", ""]
    for row in atoms:
        f = row.split()
        v = rng.normal(0.0, scale, 3) if int(f[1]) < 3 else np.zeros(3)
        lines.append(f"{f[0]} {float(v[0])!r} {float(v[1])!r} {float(v[2])!r} 0.0 0.0 0.0")
    return head + "Atoms # sphere\n\n" + "\n".join(atoms) + "\n" + "\n".join(lines) + "\n"


def run_rendered(case: object, folder: Path, data: str | None = None) -> Path:
    """Render ``case`` into ``folder`` (optionally with another data.init) and run it."""
    if folder.exists():
        shutil.rmtree(folder)
    render_case(case, folder)
    if data is not None:
        (folder / "data.init").write_text(data)
    if case.engine == "liggghts":
        liggghts.run_folder(folder, timeout=3000)
        liggghts.finish_outputs(folder, case, base_context(case))
    else:
        out = subprocess.run(engine_command(1), cwd=folder, env=engine_env(), timeout=3000,
                             capture_output=True, text=True, check=False)
        assert out.returncode == 0, (folder / "log.lammps").read_text()[-1500:]
    return folder


def chute_measures(folder: Path) -> dict[str, object]:
    """Steady-window means: velocity, bulk solid fraction, velocity profile."""
    case = json.loads((folder / "case.json").read_text())
    dt = case["timestep"]
    u, phi, prof = [], [], []
    for fr in postprocess.iter_frames(folder):
        if fr.step * dt < STEADY_FROM - 1e-9:
            continue
        flow = fr.types < 3
        base = fr.types == 3
        z_b = float((fr.x[base, 2] + fr.radius[base]).max())
        m, v, z = fr.mass[flow], fr.v[flow], fr.x[flow, 2]
        u.append(float(np.sum(m * v[:, 0]) / m.sum()))
        lo, hi = z_b + 0.010, z_b + 0.025          # bulk window, 2 to 5 small diameters up
        inside = flow & (fr.x[:, 2] >= lo) & (fr.x[:, 2] < hi)
        box = fr.box.hi - fr.box.lo
        phi.append(float(np.sum(4 / 3 * np.pi * fr.radius[inside] ** 3)
                         / (box[0] * box[1] * (hi - lo))))
        edges = z_b + 0.005 * np.arange(9)
        k = np.digitize(z, edges) - 1
        prof.append([float(np.sum(m[k == b] * v[k == b, 0]) / m[k == b].sum())
                     if np.any(k == b) else np.nan for b in range(8)])
    return {"u": float(np.mean(u)), "phi": float(np.mean(phi)),
            "profile": np.nanmean(np.array(prof), axis=0),
            "frames": len(u)}


def run_chutes(work: Path) -> dict[str, list[dict[str, object]]]:
    """All seeded chute runs of both engines (two at a time)."""
    jobs = [(eng, s) for s in SEEDS for eng in ("lammps", "liggghts")]

    def one(job: tuple[str, int]) -> tuple[str, dict[str, object]]:
        eng, seed = job
        folder = run_rendered(chute_case(eng), work / f"{eng}-{seed}", perturbed_data(seed))
        return eng, chute_measures(folder)

    out: dict[str, list[dict[str, object]]] = {"lammps": [], "liggghts": []}
    with ThreadPoolExecutor(max_workers=2) as pool:
        for eng, res in pool.map(one, jobs):
            out[eng].append(res)
    return out


def _se(values: list[float]) -> float:
    return float(np.std(values, ddof=1) / math.sqrt(len(values)))


@pytest.mark.slow
def test_chute_same_flow_on_both_engines(tmp_path: Path) -> None:
    res = run_chutes(tmp_path)
    for eng, runs in res.items():
        for r in runs:
            assert r["frames"] >= 10
        u = [r["u"] for r in runs]
        assert np.mean(u) > 0.2 and _se(u) < 0.1 * np.mean(u), (eng, u)  # a steady flow
    for key in ("u", "phi"):
        a = [r[key] for r in res["lammps"]]
        b = [r[key] for r in res["liggghts"]]
        se = math.hypot(_se(a), _se(b))
        assert abs(np.mean(a) - np.mean(b)) <= 3.0 * se, (key, a, b)
    pa = np.array([r["profile"] for r in res["lammps"]])
    pb = np.array([r["profile"] for r in res["liggghts"]])
    ok = ~np.isnan(pa).any(axis=0) & ~np.isnan(pb).any(axis=0)
    se = np.hypot(pa.std(axis=0, ddof=1), pb.std(axis=0, ddof=1)) / math.sqrt(len(SEEDS))
    diff = np.abs(pa.mean(axis=0) - pb.mean(axis=0))
    assert ok.sum() >= 6
    assert np.all(diff[ok] <= 3.0 * se[ok]), (pa.mean(axis=0), pb.mean(axis=0), se)


def test_bed_at_rest_same_contact_forces(tmp_path: Path) -> None:
    """The settled bed, untilted, 0.1 s: the base carries the weight (contact dumps of both
    engines, LIGGGHTS's converted from compute pair/gran/local), frame by frame the same."""
    support = {}
    for eng in ("lammps", "liggghts"):
        case = _hertz_case("chute-dem-segregation-reduced", eng,
                           contact={"tangential_damping": 0.0},
                           cell={"angle_deg": 0.0}, run={"settle_time": 0.0, "duration": 0.1},
                           output={"dump_interval": 0.05, "thermo_interval": 0.01})
        folder = run_rendered(case, tmp_path / eng, SETTLED.read_text())
        support[eng] = []
        for fr in postprocess.iter_frames(folder):
            c = fr.contacts
            ti, tj = fr.types[c.i], fr.types[c.j]
            fz = c.force[(ti < 3) & (tj == 3), 2].sum() - c.force[(tj < 3) & (ti == 3), 2].sum()
            support[eng].append(fz / (fr.mass[fr.types < 3].sum() * 9.81))
    assert len(support["lammps"]) == 3
    # measured 0.982, 1.018, 0.990: the bed still rings slightly after the pour
    assert np.allclose(support["lammps"], 1.0, atol=0.03)
    assert np.allclose(support["liggghts"], support["lammps"], rtol=1e-3)


def test_tilted_bed_kinetic_energy_agrees_to_3_digits(tmp_path: Path) -> None:
    """From the one settled bed tilted to 28 deg: the flowing grains' kinetic energy (from each
    engine's dump, every 0.01 s) agrees to 3 digits on both engines for the first 0.05 s,
    before chaos parts them (measured: at most 4e-4 apart to 0.05 s, then 0.3 % to 0.8 %,
    1.5 % at 0.09 s)."""
    ke = {}
    for eng in ("lammps", "liggghts"):
        case = _hertz_case("chute-dem-segregation-reduced", eng,
                           contact={"tangential_damping": 0.0},
                           cell={"angle_deg": ANGLE}, run={"settle_time": 0.0, "duration": 0.1},
                           output={"dump_interval": 0.01, "thermo_interval": 0.01})
        folder = run_rendered(case, tmp_path / eng, SETTLED.read_text())
        dt = json.loads((folder / "case.json").read_text())["timestep"]
        ke[eng] = [(fr.step * dt, 0.5 * np.sum(fr.mass[fr.types < 3, None]
                                               * fr.v[fr.types < 3] ** 2))
                   for fr in postprocess.iter_frames(folder, contacts=False)]
    (t, a), (t_b, b) = (np.array(ke[e]).T for e in ("lammps", "liggghts"))
    np.testing.assert_allclose(t, t_b, rtol=1e-12)
    assert len(t) >= 10 and np.all(np.diff(a) > 0)  # accelerating down the slope from rest
    early = (t > 0) & (t < 0.055)  # the frames to 0.05 s (steps rounded to the timestep)
    assert early.sum() == 5, t
    np.testing.assert_allclose(b[early], a[early], rtol=1e-3)
    np.testing.assert_allclose(b[t > 0], a[t > 0], rtol=0.03)  # then they part, slowly


# --------------------------------------------------------------------------- annular cell
ANNULAR_SETTLE, ANNULAR_RUN, ANNULAR_FROM = 0.25, 0.6, 0.2  # s; average after 0.2 s of turning


def annular_case(engine: str, seed: int = 5000) -> object:
    """A small Hertz annular cell (R_i = 4 d, R_o = 8 d, H = 4 d, rough walls, SI units)."""
    spec = preset(
        "annular-coupled-ngf-reduced", engine=engine, units="si",
        grains={"d_small": 0.005, "density": 2500.0},
        contact={"model": "hertz", "youngs_modulus": 5.0e6, "poisson_ratio": 0.45,
                 "restitution": 0.4, "friction": 0.4, "tangential_damping": 0.0},
        cell={"inner_radius_d": 4.0, "outer_radius_d": 8.0, "height_d": 4.0},
        run={"seed": seed, "settle_time": ANNULAR_SETTLE, "duration": ANNULAR_RUN},
        output={"dump_interval": 0.05, "thermo_interval": 0.01})
    spec["contact"].pop("kn")
    case = load_case(spec)
    spec["run"]["timestep"] = derive(case).contact_time / 25.0
    return load_case(spec)


def annular_profile(folder: Path) -> np.ndarray:
    """Time-averaged v_theta / (R_i Omega) in 1 d wide rings between the wall-grain layers.

    ``(n_rings,)``: rings from the inner wall grains' front face (R_i + d/2) outwards, up to
    the outer wall grains' face (3 rings in the 4 d wide test cell).
    """
    case = json.loads((folder / "case.json").read_text())
    geom = case["derived"]["geometry"]
    ri, ro, speed = geom["inner_radius"], geom["outer_radius"], geom["wall_speed"]
    d = case["case"]["grains"]["d_small"]
    n = math.floor((ro - ri - d) / d + 1e-9)
    edges = ri + 0.5 * d + d * np.arange(n + 1)
    sums, counts = np.zeros(n), np.zeros(n)
    for fr in postprocess.iter_frames(folder, contacts=False):
        if fr.step * case["timestep"] < ANNULAR_FROM - 1e-9:
            continue
        flow = fr.types < 3
        x, y = fr.x[flow, 0], fr.x[flow, 1]
        r = np.hypot(x, y)
        vt = (x * fr.v[flow, 1] - y * fr.v[flow, 0]) / r
        k = np.digitize(r, edges) - 1
        for b in range(n):
            sums[b] += vt[k == b].sum()
            counts[b] += np.sum(k == b)
    assert np.all(counts > 0)
    return sums / counts / speed


def floor_contacts(folder: Path) -> tuple[int, float, float]:
    """Grain contacts with the flat floor under the rough base (the wall columns of the dump):
    (count over all frames, fraction pushed upwards, largest |z| of a contact point)."""
    fz, z_max = [], 0.0
    for fr in postprocess.iter_frames(folder, contacts=False):
        w = fr.walls["bottom"]
        if len(w.index):
            fz += w.force[:, 2].tolist()
            z_max = max(z_max, float(np.abs(w.point[:, 2]).max()))
    return len(fz), float(np.mean(np.array(fz) > 0)) if fz else 0.0, z_max


def decay_length(profile: np.ndarray) -> float:
    """e-folding length of v_theta [ring widths]: least squares on ln v over the rings."""
    slope = np.polyfit(np.arange(len(profile)), np.log(profile), 1)[0]
    return -1.0 / slope


def ring_tolerance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per ring, 3 standard errors of the difference of two engines' seed means ``(n_seeds,
    n_rings)`` each, from their seed-to-seed scatter, at least 5 % of the ring's mean speed."""
    se = np.sqrt(a.var(axis=0, ddof=1) / len(a) + b.var(axis=0, ddof=1) / len(b))
    speed = 0.5 * (a.mean(axis=0) + b.mean(axis=0))
    return np.maximum(3.0 * se, 0.05 * speed)


def test_ring_tolerance_follows_each_ring_speed_and_scatter() -> None:
    """On the measured rings (docstring below) the tolerance is 0.044 / 0.054 / 0.020, well
    under the first ring's 0.27 and below the third ring's 0.032 speed; a fixed 0.04 would
    exceed the outer rings' speeds."""
    lmp = np.array([[0.276, 0.081, 0.022], [0.261, 0.077, 0.035]])
    lig = np.array([[0.250, 0.070, 0.036], [0.275, 0.106, 0.036]])
    tol = ring_tolerance(lmp, lig)
    np.testing.assert_allclose(tol, [0.0440, 0.0543, 0.0195], atol=5e-4)
    assert np.all(tol < 0.7 * 0.5 * (lmp.mean(axis=0) + lig.mean(axis=0)))
    assert np.all(np.abs(lig.mean(axis=0) - lmp.mean(axis=0)) <= tol)
    # a third ring at twice LAMMPS's speed is out, which a fixed 0.04 would let through
    doubled = lmp.mean(axis=0) * np.array([1.0, 1.0, 2.0])
    assert not np.all(np.abs(doubled - lmp.mean(axis=0)) <= tol)
    assert np.abs(doubled - lmp.mean(axis=0))[2] < 0.04


@pytest.mark.slow
def test_annular_vtheta_decay_same_on_liggghts(tmp_path: Path) -> None:
    """Measured (2 seeds each, base on concentric circles): LAMMPS rings 0.276/0.081/0.022 and
    0.261/0.077/0.035, LIGGGHTS 0.250/0.070/0.036 and 0.275/0.106/0.036 (v_theta / R_i Omega);
    decay lengths 0.89 d and 1.00 d. Tolerance per ring: 3 standard errors of the difference of
    the engines' seed means, from each engine's seed-to-seed scatter in that ring (so it
    scales with the ring's own speed and noise: 0.044, 0.054 and 0.020 on the numbers above,
    for speeds 0.27, 0.08 and 0.03), at least 5 % of the ring's speed (two seeds can agree by
    chance); 20 % on the decay length."""
    jobs = [(eng, s) for s in (5000, 5001) for eng in ("lammps", "liggghts")]

    def one(job: tuple[str, int]) -> tuple[str, np.ndarray]:
        eng, seed = job
        folder = run_rendered(annular_case(eng, seed), tmp_path / f"{eng}-{seed}")
        # grains reach the floor through the rough base's holes (256-274 contacts in all
        # frames, measured; 199-255 on a Cartesian base): the floor touches them at
        # z = 0 and pushes them up (but for the viscoelastic pull at the end of a contact:
        # 2-3 % of them, in both engines) -- on LIGGGHTS through the renamed store_force
        # columns and the added contact points
        n, up, z_max = floor_contacts(folder)
        assert n > 50 and up > 0.9 and z_max < 1e-12, (eng, seed, n, up, z_max)
        return eng, annular_profile(folder)

    with ThreadPoolExecutor(max_workers=2) as pool:
        res = list(pool.map(one, jobs))
    runs = {eng: np.array([p for e, p in res if e == eng]) for eng in ("lammps", "liggghts")}
    lmp, lig = runs["lammps"].mean(axis=0), runs["liggghts"].mean(axis=0)
    for prof in (lmp, lig):  # driven by the wall, decaying into the bulk
        assert 0.15 < prof[0] < 0.6 and np.all(np.diff(prof) < 0)
    assert np.all(np.abs(lig - lmp) <= ring_tolerance(runs["lammps"], runs["liggghts"])), (
        runs, ring_tolerance(runs["lammps"], runs["liggghts"]))
    assert decay_length(lig) == pytest.approx(decay_length(lmp), rel=0.2), (lmp, lig)
