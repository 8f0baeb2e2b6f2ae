"""Coarse-graining of dumps that segflow did not write (postprocess.foreign, `segflow fields`).

* The LAMMPS wheel's own bench chute (``bench/in.chute``: 32000 grains at 26 degrees on a
  frozen rough base, pair gran/hooke/history), cut to the half x < 20 and 200 steps, with a
  gzipped ``dump custom`` and a ``compute pair/local`` + ``property/local`` contact dump,
  coarse-grained through ``segflow fields`` and a spec; checked against a direct Gaussian
  binning of the same dump (a few lines of numpy here), mass conservation of the
  wall-bounded grid, the per-grain force balance of the contact columns and the overburden.
* A hand-written LIGGGHTS-format dump (``compute pair/gran/local pos id force_normal
  force_tangential``, a contact across the periodic boundary) with its exact contact stress.
* A uniformly sheared lattice through a Lees-Edwards spec (exact linear profile).
* Bad specs refused with the field, the value and what is allowed.
"""

from __future__ import annotations

import gzip
import itertools
import math
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from scipy.special import erf

from postprocess import foreign, read_fields
from postprocess.foreign import SpecError, case_from_spec, fields_from_spec, iter_spec_frames

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).parent / "data" / "foreign"
ANGLE = 26.0          # in.chute: fix gravity 1.0 chute 26.0
WIDTH = 1.0           # kernel width = grain diameter

def _documented_spec() -> str:
    """The example spec of :mod:`postprocess.foreign`'s docstring (an indented literal block
    after ``::``): the chute test runs what the documentation shows a user."""
    doc = foreign.__doc__ or ""
    block = doc.split("Example (the LAMMPS bench chute", 1)[1].split("::\n\n", 1)[1]
    lines = itertools.takewhile(lambda line: not line or line.startswith("    "),
                                block.splitlines())
    return textwrap.dedent("\n".join(lines)).strip() + "\n"


CHUTE_SPEC = _documented_spec()

CHUTE_TAIL = """
# --- added for segflow's foreign-data test: half the bed (x < 20), two dumps, 200 steps
region          far block 20 INF INF INF INF INF units box
delete_atoms    region far
compute         ids all property/local patom1 patom2
compute         pl all pair/local dx dy dz fx fy fz p1 p2 p3
dump            p all custom 100 particles.dump.gz id type radius mass x y z xu yu zu &
                vx vy vz fx fy fz
dump_modify     p format float %.12g
dump            c all local 100 contacts.dump c_ids[1] c_ids[2] &
                c_pl[1] c_pl[2] c_pl[3] c_pl[4] c_pl[5] c_pl[6] c_pl[7] c_pl[8] c_pl[9]
dump_modify     c format float %.12g
run             200
"""


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    return env


@pytest.fixture(scope="module")
def chute(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The bench chute run by ``lmp`` in a temporary folder, with ``spec.yaml`` beside it."""
    import lammps

    from segflow.engines.lammps import engine_env, lammps_binary

    bench = Path(lammps.__file__).parent / "share" / "lammps" / "bench"
    if not (bench / "in.chute").is_file():
        pytest.skip(f"no bench/in.chute in the LAMMPS wheel ({bench})")
    d = tmp_path_factory.mktemp("bench_chute")
    shutil.copy(bench / "data.chute", d)
    script = (bench / "in.chute").read_text()
    assert script.rstrip().endswith("run             100"), "bench in.chute changed"
    script = script.rstrip().removesuffix("run             100") + CHUTE_TAIL
    (d / "in.chute").write_text(script)
    r = subprocess.run([str(lammps_binary()), "-in", "in.chute", "-log", "log.lammps"],
                       cwd=d, env=engine_env(), capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    (d / "spec.yaml").write_text(CHUTE_SPEC)
    return d


def _read_dump(path: Path) -> list[tuple[np.ndarray, list[str], np.ndarray]]:
    """(bounds, columns, data) of every frame of a (gzipped) LAMMPS text dump."""
    with gzip.open(path, "rt") as fh:
        lines = fh.read().splitlines()
    out, k = [], 0
    while k < len(lines):
        n = int(lines[k + 3])
        bounds = np.array([[float(v) for v in ln.split()[:2]] for ln in lines[k + 5:k + 8]])
        cols = lines[k + 8].split()[2:]
        data = np.array([[float(v) for v in ln.split()] for ln in lines[k + 9:k + 9 + n]])
        out.append((bounds, cols, data))
        k += 9 + n
    return out


@pytest.fixture(scope="module")
def chute_fields(chute: Path) -> Path:
    """`segflow fields` of the bench chute: 30 bins along z, Gaussian width 1 d."""
    out = chute / "fields.h5"
    r = subprocess.run([sys.executable, "-m", "segflow", "fields", str(chute), "--spec",
                        str(chute / "spec.yaml"), "-o", str(out), "--nbins", "30",
                        "--width", str(WIDTH)], env=_env(), capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    return out


def test_bench_chute_fields_match_direct_binning(chute: Path, chute_fields: Path) -> None:
    """phi and the downslope velocity of `segflow fields` = a direct Gaussian binning of the
    dump (interior bins, rtol 1e-9); grid mass = grain mass (rtol 1e-10)."""
    f = read_fields(chute_fields)
    frames = _read_dump(chute / "particles.dump.gz")
    assert f["phi"].shape == (len(frames), 30) == (3, 30)
    edges = f["edges"]
    dz = np.diff(edges)
    for k, (bounds, cols, a) in enumerate(frames):
        c = {n: i for i, n in enumerate(cols)}
        flow = a[:, c["type"]] == 1
        z, rad = a[flow, c["z"]], a[flow, c["radius"]]
        m, vx = a[flow, c["mass"]], a[flow, c["vx"]]
        area = (bounds[0, 1] - bounds[0, 0]) * (bounds[1, 1] - bounds[1, 0])
        # the grid spans the first frame's box along z (both ends walls: the shrink-wrapped
        # faces; later frames' tops move by < 0.01 d)
        assert edges[[0, -1]] == pytest.approx(frames[0][0][2], abs=1e-12)
        assert abs(bounds[2, 1] - edges[-1]) < 0.01
        # direct binning: each grain's Gaussian (std WIDTH, cut off at 3 WIDTH and
        # renormalised, Weinhart et al. 2012) integrated over each bin
        x = np.clip(edges[None, :] - z[:, None], -3 * WIDTH, 3 * WIDTH)
        cdf = 0.5 * (1 + erf(x / (math.sqrt(2) * WIDTH)) / erf(3 / math.sqrt(2)))
        w = np.diff(cdf, axis=1)                               # (grains, bins)
        vol = 4 / 3 * np.pi * rad**3
        phi = vol @ w / (area * dz)
        v = (m * vx) @ w / (m @ w)
        interior = (edges[:-1] > edges[0] + 3 * WIDTH) & (edges[1:] < edges[-1] - 3 * WIDTH)
        bed = interior & (phi > 0.15)     # grains fill half the box along x: phi ~ 0.3
        assert bed.sum() >= 15
        np.testing.assert_allclose(f["phi"][k][interior], phi[interior], rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(f["velocity"][k, bed, 0], v[bed], rtol=1e-9, atol=1e-12)
        # a real chute profile: downslope velocity grows away from the base by > 3x
        assert v[bed][-1] > 3 * v[bed][0] > 0
        # mass: the mirror kernel keeps all of it on the wall-bounded grid
        grid_mass = float(np.sum(f["density"][k] * dz) * area)
        assert grid_mass == pytest.approx(float(m.sum()), rel=1e-10)
    assert f["mu"].shape == (3, 30)


def test_bench_chute_contacts_balance_forces(chute: Path, chute_fields: Path) -> None:
    """The mapped pair/local columns give each flowing grain's dumped force minus gravity:
    exactly (abs 1e-6, forces up to ~300) in frame 0 (no tangential history yet, and the
    velocities are those the forces were computed with); later to 1 % rms, because
    ``compute pair/local`` re-evaluates the velocity-dependent damping with the end-of-step
    velocities (an O(dt gamma) difference). The grid integral of the coarse-grained contact
    stress is the virial of the raw contact dump."""
    g = np.array([math.sin(math.radians(ANGLE)), 0.0, -math.cos(math.radians(ANGLE))])
    for k, fr in enumerate(iter_spec_frames(chute, chute / "spec.yaml", 0, 2)):
        c = fr.contacts
        net = np.zeros((fr.n, 3))
        np.add.at(net, c.i, c.fn + c.ft)
        np.add.at(net, c.j, -(c.fn + c.ft))
        flow = fr.species >= 0
        resid = fr.f[flow] - fr.mass[flow, None] * g - net[flow]
        assert np.abs(net[flow]).max() > 50
        if k == 0:
            assert np.abs(resid).max() < 1e-6
        else:
            assert np.abs(c.ft).max() > 1.0                  # tangential history built up
            rel = np.sqrt(np.mean(resid**2) / np.mean(net[flow] ** 2))
            assert rel < 1e-2, rel
    # the grid's integral of the contact + wall stress is the virial of the raw dump,
    # sum f (x) b over grain pairs and f (x) b/2 over contacts with the frozen base (equal
    # diameters: the contact point is the midpoint), frame 0 (rtol 1e-9)
    f = read_fields(chute_fields)
    bounds, cols, raw = _read_contacts(chute / "contacts.dump")
    parts = _read_dump(chute / "particles.dump.gz")[0]
    pc = {n: i for i, n in enumerate(parts[1])}
    frozen_ids = set(parts[2][parts[2][:, pc["type"]] == 2, pc["id"]].astype(int))
    cc = {n: i for i, n in enumerate(cols)}
    fvec = raw[:, [cc[f"c_pl[{k}]"] for k in (4, 5, 6)]] + raw[:, [cc[f"c_pl[{k}]"]
                                                                    for k in (7, 8, 9)]]
    bvec = raw[:, [cc[f"c_pl[{k}]"] for k in (1, 2, 3)]]
    fz1 = np.array([int(i) in frozen_ids for i in raw[:, cc["c_ids[1]"]]])
    fz2 = np.array([int(i) in frozen_ids for i in raw[:, cc["c_ids[2]"]]])
    assert not np.any(fz1 & fz2) and np.any(fz1 | fz2)
    scale = np.where(fz1 | fz2, 0.5, 1.0)
    virial = np.einsum("ka,kb,k->ab", fvec, bvec, scale)
    area = (bounds[0, 1] - bounds[0, 0]) * (bounds[1, 1] - bounds[1, 0])
    vol = area * np.diff(f["edges"])
    grid = np.einsum("kab,k->ab", f["stress_contact"][0] + f["stress_wall"][0], vol)
    assert virial[2, 2] > 1e3
    np.testing.assert_allclose(grid, virial, rtol=1e-9, atol=1e-9 * abs(virial).max())


def _read_contacts(path: Path) -> tuple[np.ndarray, list[str], np.ndarray]:
    """(bounds, columns, data) of the first frame of a LAMMPS ``dump local``."""
    lines = path.read_text().splitlines()
    n = int(lines[3])
    bounds = np.array([[float(v) for v in ln.split()[:2]] for ln in lines[5:8]])
    return bounds, lines[8].split()[2:], np.loadtxt(lines[9:9 + n], ndmin=2)


# --------------------------------------------------------------------------- LIGGGHTS
LIGGGHTS_SPEC = {
    "particles": "particles.dump", "units": "si", "dimension": 3, "timestep": 1e-6,
    "contacts": {"file": "contacts.liggghts.dump", "format": "liggghts"},
    "axes": {"flow": "x", "depth": "z"},
    "species": [{"type": 1, "name": "small", "diameter": "from_dump", "density": 2500.0},
                {"type": 2, "name": "large", "diameter": "from_dump", "density": 2500.0}],
    "boundaries": {"x": "periodic", "y": "periodic", "z": "periodic"},
    "engine": {"name": "liggghts", "version": "3.8.0"},
}


def test_liggghts_dump_fixture_exact_contact_stress() -> None:
    """tests/data/foreign: two LIGGGHTS grains touching across the periodic z face; the
    box integral of the coarse-grained contact stress is f (x) b of the one contact, with
    b = x1 - x2 taken with the minimum image (rtol 1e-10), and the grid holds both grains'
    mass exactly."""
    f = fields_from_spec(DATA, LIGGGHTS_SPEC, nbins=20, width=0.002)
    case = case_from_spec(DATA, LIGGGHTS_SPEC)
    assert [s.diameter for s in case.species] == pytest.approx([0.002, 0.003])
    vol_bin = 0.01 * 0.01 * np.diff(f.edges)
    integral = np.einsum("kij,k->ij", f.stress_contact[0], vol_bin)
    fn = np.array([0.0, 0.0, -1.5])          # on id1 (z = 8.9 mm) from id2 (z = 1.3 mm)
    ft = np.array([0.25, 0.0, 0.0])
    b = np.array([0.0, 0.0, 0.0089 - 0.0013 - 0.01])      # minimum image: -2.4 mm
    expected = np.outer(fn + ft, b)    # compressive positive: a repulsive f is along b
    assert np.abs(expected).max() > 1e-5
    np.testing.assert_allclose(integral, expected, rtol=1e-10, atol=1e-16)
    m = 2500.0 * np.pi / 6 * (0.002**3 + 0.003**3)
    assert float(np.sum(f.density[0] * vol_bin)) == pytest.approx(m, rel=1e-10)


# --------------------------------------------------------------------------- bad specs
def _bad(spec: dict, folder: Path = DATA) -> str:
    with pytest.raises(SpecError) as err:
        case_from_spec(folder, spec)
    return str(err.value)


def test_bad_specs_are_refused_naming_field_value_and_allowed() -> None:
    base = LIGGGHTS_SPEC
    msg = _bad({**base, "speces": []})
    assert "'speces'" in msg and "unknown key" in msg and "species" in msg
    msg = _bad({**base, "species": [{**base["species"][0], "diameter": -1.0}]})
    assert "species.0.diameter" in msg and "-1.0" in msg and "greater than 0" in msg
    msg = _bad({**base, "axes": {"flow": "z", "depth": "z"}})
    assert "axes" in msg and "'z'" in msg and "must differ" in msg
    msg = _bad({**base, "boundaries": {"z": "wall"}})
    assert "boundaries.z" in msg and "'wall'" in msg and "periodic" in msg
    msg = _bad({**base, "boundaries": {"z": "open", "lees_edwards": {"shear_rate": 1.0}}})
    assert "lees_edwards" in msg and "'z'" in msg
    msg = _bad({**base, "columns": {"rad": "radiuss"}})
    assert "columns.rad" in msg and "'radiuss'" in msg and "allowed" in msg
    msg = _bad({**base, "particles": "nothere.dump"})
    assert "'particles'" in msg and "nothere.dump" in msg


def test_cli_bad_spec_is_one_line_error_no_traceback(tmp_path: Path) -> None:
    spec = tmp_path / "spec.yaml"
    spec.write_text("particles: particles.dump\ntimestep: -1\naxes: {flow: x, depth: z}\n"
                    "species: [{type: 1, name: a, diameter: 1, density: 1}]\n")
    r = subprocess.run([sys.executable, "-m", "segflow", "fields", str(DATA), "--spec",
                        str(spec), "-o", str(tmp_path / "o.h5")], env=_env(),
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    assert "timestep" in r.stderr and "-1" in r.stderr
    assert not (tmp_path / "o.h5").exists()


# --------------------------------------------------------------------------- Lees-Edwards
def _write_sheared_lattice(path: Path, gdot: float, length: float = 10.0) -> None:
    """A simple cubic lattice (spacing 1 d, 4 x 4 x 10) in a periodic box with the uniform
    shear v_x = gdot (z - L/2): the velocity field of a Lees-Edwards cell, dump custom."""
    g = np.arange(0.5, 4.0, 1.0)
    gz = np.arange(0.5, length, 1.0)
    x, y, z = (a.ravel() for a in np.meshgrid(g, g, gz, indexing="ij"))
    n = x.size
    rows = [f"{i + 1} 1 0.5 {x[i]} {y[i]} {z[i]} {gdot * (z[i] - length / 2):.15g} 0 0"
            for i in range(n)]
    path.write_text(f"ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n{n}\nITEM: BOX BOUNDS pp pp pp\n"
                    f"0 4\n0 4\n0 {length}\nITEM: ATOMS id type radius x y z vx vy vz\n"
                    + "\n".join(rows) + "\n")


def test_lees_edwards_spec_gives_the_uniform_shear_at_the_boundary(tmp_path: Path) -> None:
    """With boundaries.lees_edwards the depth-axis images move at gdot L: the profile of a
    uniformly sheared lattice is V_x = gdot (z - L/2) and dV_x/dz = gdot in every bin, the
    boundary bins included (rtol 1e-9), with no kinetic stress (1e-12); without it the
    boundary bins mix the two sides of the velocity jump (errors > 1 gdot d)."""
    gdot = 0.1
    _write_sheared_lattice(tmp_path / "lattice.dump", gdot)
    spec = {"particles": "lattice.dump", "timestep": 1e-3, "axes": {"flow": "x", "depth": "z"},
            "species": [{"type": 1, "name": "grains", "diameter": 1.0, "density": 1.0}],
            "boundaries": {"lees_edwards": {"shear_rate": gdot}}}
    f = fields_from_spec(tmp_path, spec, nbins=10, width=1.0)
    np.testing.assert_allclose(f.velocity[0, :, 0], gdot * (f.z - 5.0), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(f.shear_rate[0], gdot, rtol=1e-9)
    assert np.abs(f.stress_kinetic[0]).max() < 1e-12
    plain = fields_from_spec(tmp_path, {**spec, "boundaries": {}}, nbins=10, width=1.0)
    err = np.abs(plain.velocity[0, :, 0] - gdot * (plain.z - 5.0))
    assert err[[0, -1]].min() > gdot * 1.0 and err[4:6].max() < 1e-9


# --------------------------------------------------------------------------- guarded specs
D_SI, RHO_SI, L_SI = 0.005, 2500.0, 0.04       # 5 mm grains in a 4 cm box, metres


def _write_si_dump(path: Path, frames: int = 12, columns: str = "id type radius mass",
                   types: tuple[int, ...] = (1,)) -> int:
    """A loose 7 x 7 x 7 lattice of 5 mm grains (SI units) in a 0.04 m box, periodic in x
    and y, walls in z; grains move at 0.1 m/s downslope plus a seeded jitter. ``columns``
    picks the id/type/size/mass columns (``radius`` and ``mass`` may be left out)."""
    rng = np.random.default_rng(7)
    g = (np.arange(7) + 0.5) * L_SI / 7
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    n = x.shape[0]
    t = np.resize(np.asarray(types), n)
    m = RHO_SI * np.pi * D_SI**3 / 6
    head = columns.split()
    out = []
    for k in range(frames):
        v = np.c_[np.full(n, 0.1), np.zeros(n), np.zeros(n)] + rng.normal(0, 0.01, (n, 3))
        rows = []
        for i in range(n):
            vals = {"id": f"{i + 1}", "type": f"{t[i]}", "radius": f"{D_SI / 2}",
                    "mass": f"{m:.12g}"}
            rows.append(" ".join([vals[c] for c in head]
                                 + [f"{a:.9g}" for a in (*x[i], *v[i])]))
        out.append(f"ITEM: TIMESTEP\n{1000 * k}\nITEM: NUMBER OF ATOMS\n{n}\n"
                   f"ITEM: BOX BOUNDS pp pp fm\n0 {L_SI}\n0 {L_SI}\n0 {L_SI}\n"
                   f"ITEM: ATOMS {columns} x y z vx vy vz\n" + "\n".join(rows) + "\n")
    path.write_text("".join(out))
    return n


def _si_spec(**over) -> dict:
    spec = {"particles": "p.dump", "units": "si", "timestep": 1e-5,
            "axes": {"flow": "x", "depth": "z"},
            "species": [{"type": 1, "name": "grains", "diameter": D_SI, "density": RHO_SI}],
            "boundaries": {"z": "wall"}}
    return {**spec, **over}


class _Result:
    def __init__(self, returncode: int, stderr: str) -> None:
        self.returncode, self.stderr = returncode, stderr


def _cli(folder: Path, spec: dict, tmp_path: Path, capsys, *extra: str) -> _Result:
    """`segflow fields FOLDER --spec SPEC` through the CLI's main, in this process."""
    import yaml

    from segflow.cli import main

    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(spec))
    capsys.readouterr()
    rc = main(["fields", str(folder), "--spec", str(path), "-o", str(tmp_path / "out.h5"),
               *extra])
    return _Result(rc, capsys.readouterr().err)


def _one_line_refusal(r: _Result, *needles: str) -> str:
    assert r.returncode == 2, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("segflow: error: "), r.stderr
    assert "Traceback" not in r.stderr and "case.json" not in r.stderr
    assert "np." not in r.stderr and "int64" not in r.stderr
    for n in needles:
        assert n in lines[0], (n, lines[0])
    return lines[0]


def test_the_unit_slip_reproducers_end_in_one_line_within_seconds(tmp_path, capsys):
    """The diameter in mm on a dump in metres, and --width 0.5 on a correct spec: each is
    one 'segflow: error:' line naming both values, exit 2, no output file, in under 20 s
    (the refusal reads only the first frame)."""
    import time

    _write_si_dump(tmp_path / "p.dump")
    t0 = time.monotonic()
    mm = _si_spec(species=[{"type": 1, "name": "grains", "diameter": 5.0, "density": RHO_SI}])
    import yaml

    (tmp_path / "mm.yaml").write_text(yaml.safe_dump(mm))
    r = subprocess.run([sys.executable, "-m", "segflow", "fields", str(tmp_path), "--spec",
                        str(tmp_path / "mm.yaml")], env=_env(), capture_output=True,
                       text=True, timeout=120)                 # a fresh process, as typed
    _one_line_refusal(_Result(r.returncode, r.stderr), "diameter 5 in the spec", "0.005",
                      "species")
    _one_line_refusal(_cli(tmp_path, _si_spec(), tmp_path, capsys, "--width", "0.5"),
                      "kernel width 0.5", "cut-off 1.5", "length 0.04")
    assert time.monotonic() - t0 < 20.0
    assert not (tmp_path / "out.h5").exists() and not (tmp_path / "fields.h5").exists()
    # the correct spec runs: phi of the lattice, (pi/6) (7 d / L)^3 in the bulk, to 1e-9
    r = _cli(tmp_path, _si_spec(), tmp_path, capsys, "--nbins", "8", "--width", "0.005")
    assert r.returncode == 0, r.stderr
    assert "expected work: 12 frames x 343 grains" in r.stderr
    f = read_fields(tmp_path / "out.h5")
    phi = np.pi / 6 * (7 * D_SI / L_SI) ** 3
    assert f["phi"].shape == (12, 8)
    assert np.mean(f["phi"]) == pytest.approx(phi, rel=1e-9)       # walls: mass kept
    np.testing.assert_allclose(f["velocity"][..., 0].mean(), 0.1, rtol=0.01)


def test_spec_checked_against_the_dump_before_reading_frames(tmp_path):
    """Each mismatch of spec and dump is one SpecError naming the field and both sides."""
    n = _write_si_dump(tmp_path / "p.dump")
    msg = _bad(_si_spec(units="lj"), tmp_path)
    assert "field 'units' = 'lj'" in msg and "diameter 0.005" in msg and "units: si" in msg
    msg = _bad(_si_spec(columns={"c_r": "radius"}), tmp_path)
    assert "field 'columns'" in msg and "['c_r']" in msg and "radius mass x y z" in msg
    msg = _bad(_si_spec(species=[{"type": 1, "name": "g", "diameter": D_SI, "density": 1000.0}]),
               tmp_path)
    assert "density 1000 in the spec" in msg and "density 2500 (mass / volume)" in msg
    _write_si_dump(tmp_path / "p.dump", types=(1, 2))
    msg = _bad(_si_spec(), tmp_path)
    assert "atom types [2]" in msg and "lists [1]" in msg
    # no radius column: refused unless the spec says the diameters are its own
    _write_si_dump(tmp_path / "p.dump", frames=2, columns="id type")
    msg = _bad(_si_spec(), tmp_path)
    assert "no radius or diameter column" in msg and "diameters_from_spec" in msg
    f = fields_from_spec(tmp_path, _si_spec(diameters_from_spec=True), nbins=8, width=D_SI)
    assert np.mean(f.phi) == pytest.approx(np.pi / 6 * (7 * D_SI / L_SI) ** 3, rel=1e-9)
    assert f.density.sum() * np.diff(f.edges)[0] * L_SI**2 / 2 == pytest.approx(
        n * RHO_SI * np.pi * D_SI**3 / 6, rel=1e-9)                    # mean of 2 frames
    # ... and then the box must hold them: 5 cm "grains" in a 4 cm box cannot be, nor 343
    # grains of 1 cm
    big = _si_spec(diameters_from_spec=True,
                   species=[{"type": 1, "name": "g", "diameter": 0.05, "density": RHO_SI}])
    msg = _bad(big, tmp_path)
    assert "shorter than a grain (0.05)" in msg and "0.04 long along x" in msg
    dense = _si_spec(diameters_from_spec=True,
                     species=[{"type": 1, "name": "g", "diameter": 0.01, "density": RHO_SI}])
    msg = _bad(dense, tmp_path)        # 343 grains of 1 cm: 2.8 times the box volume
    assert "exceeds the box" in msg


def test_work_is_printed_bounded_and_tracked(tmp_path, capsys):
    """The expected work is printed before the frames are read; above --max-work it is one
    refusal line, --yes runs it; the progress tracker reports frames done and time left."""
    from postprocess.fields import track_frames

    _write_si_dump(tmp_path / "p.dump")
    line = _one_line_refusal(_cli(tmp_path, _si_spec(), tmp_path, capsys, "--max-work", "1e4"),
                             "above the bound of 1e+04 kernel weights", "--yes")
    assert "12 frames x 343 grains" in line
    r = _cli(tmp_path, _si_spec(), tmp_path, capsys, "--max-work", "1e4", "--yes", "--nbins", "8")
    assert r.returncode == 0 and (tmp_path / "out.h5").is_file(), r.stderr
    lines: list[str] = []
    assert list(track_frames(range(5), 5, lines.append, interval=0.0)) == list(range(5))
    assert lines[0].startswith("fields: frame 1 of 5 done in") and "s left" in lines[0]
    assert lines[-1].startswith("fields: 5 frames in")


def test_damaged_gz_and_unreadable_dumps_are_one_line(tmp_path, capsys):
    """A gzipped dump cut mid-stream still gives its whole frames with one warning line;
    a dump that is gzip garbage, or a folder where the dump should be, one error line."""
    _write_si_dump(tmp_path / "p.dump", frames=6)
    raw = (tmp_path / "p.dump").read_bytes()
    gz = gzip.compress(raw)
    (tmp_path / "p.dump.gz").write_bytes(gz[: len(gz) * 3 // 4])
    r = _cli(tmp_path, _si_spec(particles="p.dump.gz"), tmp_path, capsys, "--nbins", "8")
    assert r.returncode == 0, r.stderr
    warn = [ln for ln in r.stderr.splitlines() if "warning" in ln]
    assert len(warn) == 1 and "p.dump.gz" in warn[0] and "Traceback" not in r.stderr
    assert read_fields(tmp_path / "out.h5")["phi"].shape[0] in (4, 5)
    (tmp_path / "bad.dump.gz").write_bytes(b"\x1f\x8b\x08\x00" + bytes(range(200)))
    _one_line_refusal(_cli(tmp_path, _si_spec(particles="bad.dump.gz"), tmp_path, capsys),
                      "bad.dump.gz: cannot be read")
    (tmp_path / "dir.dump").mkdir()
    _one_line_refusal(_cli(tmp_path, _si_spec(particles="dir.dump"), tmp_path, capsys),
                      "'dir.dump'", "no such file")
