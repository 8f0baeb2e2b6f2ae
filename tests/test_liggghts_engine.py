"""LIGGGHTS as an engine: discovery, command line, validation refusals, rendered scripts."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import postprocess
from segflow.case import CaseError, load_case
from segflow.engines import liggghts
from segflow.presets import preset
from segflow.render import render_script
from segflow.run import run_case

needs_liggghts = pytest.mark.requires("liggghts")
TD = liggghts.tangential_damping_ratio(0.45)
REFUSED = "engine 'liggghts' cannot run this case correctly"


def _chute(**over: object) -> dict:
    base = {"engine": "liggghts", "contact": {"tangential_damping": 0.0}}
    spec = preset("chute-dem-segregation-reduced", **base)
    for key, value in over.items():
        if isinstance(value, dict):
            spec[key] = {**spec[key], **value}
        else:
            spec[key] = value
    return spec


@pytest.mark.parametrize(("over", "field", "words"), [
    ({"contact": {"youngs_modulus": 1.0e6}}, "contact.youngs_modulus",
     ["5e+06 Pa", "engine 'lammps'"]),
    ({"contact": {"restitution": 0.05}}, "contact.restitution", ["0.05 < e <= 1"]),
    ({"contact": {"tangential_damping": 0.5}}, "contact.tangential_damping",
     [f"{TD:.6g}", "sqrt(2(1-nu)/(2-nu))"]),
    ({"run": {"restart_interval": 0.5}}, "run.restart_interval", ["LAMMPS restart"]),
])
def test_engine_limits_refused_in_validation(over: dict, field: str, words: list[str]) -> None:
    with pytest.raises(CaseError) as err:
        load_case(_chute(**over))
    msg = str(err.value)
    assert f"field '{field}'" in msg and REFUSED in msg, msg
    for w in words:
        assert w in msg, msg


def test_cells_and_contact_laws_liggghts_cannot_run() -> None:
    cases = {
        "cell.kind": preset("shear-bancroft-johnson-2021-reduced", engine="liggghts"),
        "cell.dimension": preset("chute2d-large-grains-friction-reduced", engine="liggghts"),
        "contact.model": preset("chute-coupled-ngf-reduced", engine="liggghts"),
    }
    reasons = {"cell.kind": "triclinic boxes no ghost atoms", "cell.dimension": "discs",
               "contact.model": "per unit effective mass"}
    for field, spec in cases.items():
        with pytest.raises(CaseError) as err:
            load_case(spec)
        msg = str(err.value)
        assert f"field '{field}'" in msg and reasons[field] in msg, msg
        assert "use engine 'lammps'" in msg or "engine 'lammps'" in msg, msg
    # the same cases are fine on LAMMPS, and the limits accept their boundary values
    for spec in cases.values():
        load_case({**spec, "engine": "lammps"})
    load_case(_chute(contact={"youngs_modulus": 5.0e6, "tangential_damping": TD}))


def test_missing_binary_says_how_to_install(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SEGFLOW_LIGGGHTS", "/nonexistent/liggghts")
    liggghts.binary.cache_clear()
    try:
        with pytest.raises(liggghts.LiggghtsError, match="apt-get install liggghts"):
            liggghts.binary()
        assert not liggghts.available()
    finally:
        liggghts.binary.cache_clear()


@needs_liggghts
def test_version_and_command_line() -> None:
    assert re.fullmatch(r"LIGGGHTS-PUBLIC \d+\.\d+\.\d+", liggghts.version())
    one = liggghts.command(1)
    assert one[0] == str(liggghts.binary()) and one[1:3] == ["-in", "in.segflow"]
    two = liggghts.command(2)
    assert two[:3] == [str(liggghts.mpirun()), "-n", "2"] and "openmpi" in two[0]
    for bad in (0, 1.5, "2"):
        with pytest.raises(liggghts.LiggghtsError, match="nprocs"):
            liggghts.command(bad)  # type: ignore[arg-type]
    with pytest.raises(liggghts.LiggghtsError, match="launcher"):
        liggghts.command(2, launcher="sh -c")


def test_rendered_script_holds_only_mapped_numbers() -> None:
    case = load_case(_chute(contact={"tangential_damping": TD}))
    script = render_script(case)
    assert "shell" not in script and "pair_style      gran model hertz tangential history\n" \
        in script
    vals = {m.group(1): m.group(2).split() for m in re.finditer(
        r"property/global (\w+) peratomtype(?:pair 4)? ([^\n]+)", script)}
    assert vals["youngsModulus"] == ["5000000.0"] * 4
    assert vals["poissonsRatio"] == ["0.45"] * 4
    assert vals["coefficientRestitution"] == ["0.4"] * 16
    assert vals["coefficientFriction"] == ["0.4"] * 16
    off = render_script(load_case(_chute()))
    assert "tangential_damping off" in off and "tangential_damping off" not in script


@needs_liggghts
def test_two_ranks_through_the_driver(tmp_path: Path) -> None:
    """run_case on 2 Open MPI ranks: every grain kept, contacts unique, forces balanced."""
    case = load_case(_chute(run={"settle_time": 0.15, "duration": 0.05},
                            output={"dump_interval": 0.05, "thermo_interval": 0.01}))
    folder = run_case(case, tmp_path / "chute", nprocs=2)
    run = (folder / "run.json").read_text()
    assert '"liggghts"' in run and "LIGGGHTS-PUBLIC 3.8.0" in run
    frames = list(postprocess.iter_frames(folder))
    assert len(frames) == 2
    fr = frames[-1]
    assert fr.n == 294 and np.all(np.isfinite(fr.v))
    c = fr.contacts
    assert len(c) > 100
    key = np.minimum(fr.ids[c.i], fr.ids[c.j]) * 10**6 + np.maximum(fr.ids[c.i], fr.ids[c.j])
    assert np.unique(key).size == key.size
    # the converted dump: branch vectors shorter than the radii sum (overlap), normal force
    # along the branch vector and repulsive in nearly all contacts, tangential force normal to it
    gap = np.linalg.norm(c.b, axis=1) - (fr.radius[c.i] + fr.radius[c.j])
    assert np.all(gap < 1e-9)
    cos = np.einsum("ij,ij->i", c.fn, c.b) / (np.linalg.norm(c.fn, axis=1)
                                              * np.linalg.norm(c.b, axis=1) + 1e-300)
    assert np.mean(cos > 0.999) > 0.9
    tn = np.einsum("ij,ij->i", c.ft, c.b)
    assert np.all(np.abs(tn) <= 1e-6 * np.linalg.norm(c.ft, axis=1)
                  * np.linalg.norm(c.b, axis=1) + 1e-18)


# --------------------------------------------------------------------------- campaign
def _campaign(tmp_path: Path, engine: str | None, chute_on_liggghts: bool) -> Path:
    import yaml

    from tests.workflow.conftest import TINY

    cfg = yaml.safe_load(TINY.read_text())
    if engine is not None:
        cfg["engine"] = engine
    if chute_on_liggghts:
        cfg["cases"]["chute"] = {
            "preset": "chute-dem-segregation-reduced", "description": "LIGGGHTS chute",
            "overrides": {"engine": "liggghts", "contact": {"tangential_damping": 0.0},
                          "run": {"settle_time": 0.12, "duration": 0.06},
                          "output": {"dump_interval": 0.03, "thermo_interval": 0.01}}}
    path = tmp_path / "campaign.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path


def test_campaign_engine_key_checked_at_start(tmp_path: Path) -> None:
    from tests.workflow.conftest import snakemake

    bad = snakemake(tmp_path, "--configfile", _campaign(tmp_path, "liggghts", False), "-n")
    text = bad.stdout + bad.stderr
    assert bad.returncode != 0 and "Job stats" not in text
    # the first case it meets: linear contacts (chute, annular) are not mapped onto LIGGGHTS
    assert REFUSED in text and "field 'contact.model'" in text, text[-2000:]
    enum = snakemake(tmp_path, "--configfile", _campaign(tmp_path, "abaqus", False), "-n")
    assert enum.returncode != 0 and "'abaqus' is not one of" in enum.stdout + enum.stderr
    ok = snakemake(tmp_path, "--configfile", _campaign(tmp_path, None, True), "-n")
    assert ok.returncode == 0 and "Job stats" in ok.stdout, ok.stderr[-2000:]


@needs_liggghts
@pytest.mark.slow
def test_liggghts_case_through_the_campaign_rules(tmp_path: Path) -> None:
    """One LIGGGHTS chute through the real render, DEM and fields rules of the campaign."""
    import h5py

    from tests.workflow.conftest import snakemake

    cfg = _campaign(tmp_path, None, True)
    proc = snakemake(tmp_path, "results/fields/chute.h5", "--configfile", cfg, "--cores", "2",
                     timeout=900)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    run = (tmp_path / "results/dem/chute/run.json").read_text()
    assert '"name": "liggghts"' in run
    with h5py.File(tmp_path / "results/fields/chute.h5") as h5:
        text = " ".join(str(v) for v in h5.attrs.values())
        assert "liggghts" in text
        phi = next(h5[k][()] for k in ("phi", "fields/phi") if k in h5)
        assert np.nanmax(phi) > 0.4  # a packed bed, read from the LIGGGHTS dumps


def test_dump_conversion_to_the_contract(tmp_path: Path) -> None:
    """Wall columns renamed, contact points on the wall surfaces; branch vectors by minimum
    image across a periodic boundary (LIGGGHTS writes wrapped positions)."""
    cols = ("id type radius mass x y z ix iy iz xu yu zu vx vy vz omegax omegay omegaz fx fy fz "
            "f_force_wall_inner[1] f_force_wall_inner[2] f_force_wall_inner[3] "
            "f_force_wall_bottom[1] f_force_wall_bottom[2] f_force_wall_bottom[3]")
    rows = ["1 1 0.0025 1e-4 0.03 0.04 0.002 0 0 0 0.03 0.04 0.002" + " 0" * 9
            + " 0.3 0.4 0 0 0 0.5",
            "2 1 0.0025 1e-4 0.01 0.0 0.01 0 0 0 0.01 0.0 0.01" + " 0" * 9 + " 0 0 0 0 0 0"]
    head = "ITEM: TIMESTEP\n10\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS ff ff fm\n" \
           "-0.1 0.1\n-0.1 0.1\n0 0.1\nITEM: ATOMS " + cols + "\n"
    p = tmp_path / "particles.dump"
    p.write_text(head + "\n".join(rows) + "\n")
    assert liggghts.convert_particles(p, {"inner": ("zcylinder", 0.05),
                                          "bottom": ("zplane", 0.0)}) == 1
    lines = p.read_text().splitlines()
    names = lines[8].split()[2:]
    assert names[22:] == ["inner_fx", "inner_fy", "inner_fz", "bottom_fx", "bottom_fy",
                          "bottom_fz", "inner_cx", "inner_cy", "inner_cz", "bottom_cx",
                          "bottom_cy", "bottom_cz"]
    a = np.array(lines[9].split(), float)
    np.testing.assert_allclose(a[28:31], [0.03, 0.04, 0.002])   # r = 0.05 along (3, 4)/5
    np.testing.assert_allclose(a[31:34], [0.03, 0.04, 0.0])     # on the floor
    assert np.all(np.array(lines[10].split(), float)[28:] == 0.0)  # touches no wall
    # contacts: grain 1 near x = 0.099, grain 2 near x = -0.099 in a box periodic in x
    local = ("ITEM: TIMESTEP\n10\nITEM: NUMBER OF ENTRIES\n1\nITEM: BOX BOUNDS pp pp fm\n"
             "-0.1 0.1\n-0.1 0.1\n0 0.1\nITEM: ENTRIES " + " ".join(
                 f"c_cpair[{k}]" for k in range(1, 16)) + "\n"
             "0.0985 0.0 0.01 -0.0985 0.0 0.01 7 9 1 -2.0 0.0 0.0 0.0 0.5 0.0\n")
    src, dst = tmp_path / "c.liggghts.dump", tmp_path / "contacts.dump"
    src.write_text(local)
    assert liggghts.convert_contacts(src, dst) == 1
    out = dst.read_text().splitlines()
    assert out[8].split()[2:] == list(liggghts.CONTACT_COLUMNS)
    vals = np.array(out[9].split(), float)
    np.testing.assert_allclose(vals, [7, 9, -2.0, 0, 0, 0, 0.5, 0, -0.003, 0, 0], atol=1e-12)
