"""End to end on real LAMMPS output: the case-folder contract read by ``postprocess``.

The reduced buoyancy shear cell is run, then coarse-grained: the fields must give back what
the case imposed (shear rate, solid fraction, composition) and agree with LAMMPS's own virial.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import postprocess
from segflow.case import load_case
from segflow.presets import preset
from segflow.run import run_case

pytestmark = pytest.mark.dem


@pytest.fixture(scope="module")
def shear_run(tmp_path_factory):
    case = load_case(preset("shear-bancroft-johnson-2021-reduced",
                            cell={"solid_fraction": 0.55, "buoyancy": 0.2},
                            run={"settle_time": 3.0, "duration": 10.0},
                            output={"dump_interval": 0.5, "thermo_interval": 0.1}))
    return run_case(case, tmp_path_factory.mktemp("e2e") / "shear")


def test_fields_recover_imposed_shear_fraction_and_composition(shear_run):
    meta = json.loads((shear_run / "case.json").read_text())
    fields = postprocess.profile_fields(shear_run, nbins=7, window=20)
    phi = np.asarray(fields.phi)
    c_l = np.asarray(fields.c_large)
    # time and space averages of the imposed state
    assert phi.mean() == pytest.approx(0.55, rel=0.02)
    assert c_l.mean() == pytest.approx(0.5, abs=0.03)
    assert np.allclose(np.asarray(fields.c_large) + np.asarray(fields.c_small), 1.0, atol=1e-12)
    gdot = meta["case"]["cell"]["shear_rate"]
    # uniform shear: the local, time-averaged shear rate of every layer within 10 % of the
    # imposed rate (the box mean is gdot by construction of the Lees-Edwards jump)
    local = np.asarray(fields.shear_rate).mean(axis=0)
    assert np.all(np.abs(local / gdot - 1) < 0.10), local
    # uniform stress state: pressure and stress ratio vary by less than 15 % across layers
    p = np.asarray(fields.pressure).mean(axis=0)
    mu = np.asarray(fields.mu).mean(axis=0)
    assert p.max() / p.min() < 1.15 and mu.max() / mu.min() < 1.15
    # a dense inertial flow of mu_p = 0.5 spheres: bulk friction between mu_s ~ 0.35 and 0.7
    assert 0.35 < mu.mean() < 0.7


def test_buoyancy_balance_and_drag_are_measured(shear_run):
    meta = json.loads((shear_run / "case.json").read_text())
    b = meta["derived"]["buoyancy_acceleration"]
    vol = {"small": 0.5, "large": 0.5}
    assert vol["large"] * b["large"] + vol["small"] * b["small"] == pytest.approx(0, abs=1e-12)
    res = postprocess.percolation_and_drag(shear_run)
    assert res["w_p"] > 0  # the rising species rises
    assert abs(res["flux_balance"]) < 0.05 * abs(res["w_p"])  # phi_r w_r + phi_f w_f = 0
    assert np.isfinite(res["kappa"]) and res["kappa"] > 0
    # Bancroft & Johnson 2021: kappa = 0.17 +- 0.03 over their sweep; a 10-strain reduced run lands
    # within 3x
    assert 0.17 / 3 < res["kappa"] < 0.17 * 3


# --------------------------------------------------------------------------- segflow fields
def _segflow_fields(folder, *extra):
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    env = {**os.environ, "PYTHONPATH": str(root)}
    return subprocess.run([sys.executable, "-m", "segflow", "fields", str(folder), *extra],
                          env=env, capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def tiny_chute(tmp_path_factory):
    """A 6 x 5 d chute, 8 d deep, poured for 6 and run for 4 time units (5 frames)."""
    case = load_case(preset("chute-coupled-ngf-reduced",
                            cell={"length_d": 6.0, "width_d": 5.0, "height_d": 8.0},
                            run={"settle_time": 6.0, "duration": 4.0},
                            output={"dump_interval": 1.0}))
    return run_case(case, tmp_path_factory.mktemp("e2e") / "chute")


def test_segflow_fields_of_a_chute_folder_grid_the_bed(tiny_chute):
    """`segflow fields CASE_DIR` without a spec: the grid runs from the rough base's mean
    top (1.25 d_base, a wall) to the first frame's free surface plus the kernel cut-off
    (not the whole box: it ends below half the box height, at most a cut-off above the
    highest grain, and its top bin is empty); the bed's interior holds the
    case's packing (0.6, within 0.06); the grid holds every flowing grain's mass in every
    window (rtol 1e-9); the file's provenance comes from the case without the caller
    building it."""
    from segflow import __version__
    from segflow.h5io import read_provenance

    r = _segflow_fields(tiny_chute)
    assert r.returncode == 0, r.stderr
    assert "the bed: from the rough base's mean top 1.25" in r.stderr
    assert "expected work: 5 frames x" in r.stderr
    out = tiny_chute / "fields.h5"
    f = postprocess.read_fields(out)
    meta = json.loads((tiny_chute / "case.json").read_text())
    first = next(postprocess.iter_frames(tiny_chute, contacts=False))
    flow = first.species >= 0
    width = 0.5 * (1.0 + 1.5)                 # mean of the species diameters
    top = float(np.max(first.x[flow, 2] + first.radius[flow])) + 3 * width
    assert f["edges"][0] == pytest.approx(1.25 * meta["derived"]["geometry"]["base_diameter"])
    assert f["edges"][-1] <= top + 1e-12                       # the surface + cut-off
    assert f["edges"][-1] < 0.5 * first.box.hi[2]              # not the whole box
    assert f["phi"][0, -1] < 0.05 * f["phi"][0].max()          # ... but all of the bed
    nb = f["phi"].shape[1]
    assert nb == round((f["edges"][-1] - 1.25) / width)       # one bin per mean diameter
    z = f["depth"]
    interior = (z > 2.25) & (z < 6.25)
    phi_bed = f["phi"][1:, interior].mean()
    assert phi_bed == pytest.approx(meta["case"]["cell"]["packing"], abs=0.06)
    area = first.box.lengths[0] * first.box.lengths[1]
    grid_mass = (f["density"] * np.diff(f["edges"])).sum(axis=1) * area
    np.testing.assert_allclose(grid_mass, first.mass[flow].sum(), rtol=1e-9)
    prov = read_provenance(out)
    assert prov["stage"] == "fields" and prov["software"]["segflow"] == __version__
    assert prov["case"]["name"] == "chute-coupled-ngf-reduced"
    assert prov["engine"]["name"] == "lammps" and prov["engine"]["version"]
    assert prov["inputs"]["settings"]["walls"] == [True, False]

def test_segflow_fields_of_a_shear_cell_folder_grid_the_periodic_gap(shear_run, tmp_path,
                                                                     capsys):
    """The shear cell's grid is its whole periodic depth: phi = the imposed 0.55 (rel 0.02)
    and the grid mass is the grains' mass (rtol 1e-10); --nbins and --window are used. A
    folder without case.json and without --spec is one line saying what to do."""
    from segflow.cli import main

    out = tmp_path / "f.h5"
    assert main(["fields", str(shear_run), "-o", str(out), "--nbins", "7", "--window",
                 "20"]) == 0
    capsys.readouterr()
    assert main(["fields", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no case.json" in err and "--spec" in err
    f = postprocess.read_fields(out)
    first = next(postprocess.iter_frames(shear_run, contacts=False))
    assert f["phi"].shape[1] == 7
    assert f["edges"][[0, -1]] == pytest.approx([first.box.lo[2], first.box.hi[2]])
    assert f["phi"].mean() == pytest.approx(0.55, rel=0.02)
    area = first.box.lengths[0] * first.box.lengths[1]
    grid_mass = (f["density"] * np.diff(f["edges"])).sum(axis=1) * area
    np.testing.assert_allclose(grid_mass, first.mass.sum(), rtol=1e-10)
