"""Real LAMMPS runs of the three cells at reduced size, each checked for its physics.

Each case runs once per test session (module fixtures) and is checked on its particle dumps.
Tolerances are stated at each assertion.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from dumpio import frames

from segflow.case import load_case
from segflow.presets import preset
from segflow.run import run_case, thermo_table

pytestmark = pytest.mark.dem


def _no_lost_atoms(folder, n_expected):
    th = thermo_table(folder)
    assert np.all(th["atoms"] == n_expected), "atoms were lost during the run"
    fr = frames(folder / "particles.dump")
    assert all(len(f["id"]) == n_expected for f in fr)
    return fr


def _run(tmp_path_factory, preset_name, label, **overrides):
    case = load_case(preset(preset_name, **overrides))
    return run_case(case, tmp_path_factory.mktemp("dem") / label)


@pytest.fixture(scope="module")
def chute3d(tmp_path_factory):
    return _run(tmp_path_factory, "chute-coupled-ngf-reduced", "chute3d",
                run={"settle_time": 8.0, "duration": 20.0}, output={"dump_interval": 1.0})


@pytest.fixture(scope="module")
def chute2d(tmp_path_factory):
    return _run(tmp_path_factory, "chute2d-large-grains-friction-reduced", "chute2d",
                run={"settle_time": 8.0, "duration": 15.0}, output={"dump_interval": 1.0})


@pytest.fixture(scope="module")
def shear(tmp_path_factory):
    return _run(tmp_path_factory, "shear-bancroft-johnson-2021-reduced", "shear",
                cell={"solid_fraction": 0.5, "buoyancy": 1.0},
                run={"settle_time": 3.0, "duration": 15.0}, output={"dump_interval": 0.5})


@pytest.fixture(scope="module")
def annular(tmp_path_factory):
    return _run(tmp_path_factory, "annular-coupled-ngf-reduced", "annular",
                run={"settle_time": 8.0, "duration": 10.0}, output={"dump_interval": 1.0})


def _layer_means(height, value, n_layers):
    edges = np.linspace(height.min(), height.max(), n_layers + 1)
    idx = np.clip(np.digitize(height, edges) - 1, 0, n_layers - 1)
    return np.array([value[idx == k].mean() for k in range(n_layers)])


@pytest.mark.parametrize("which", ["chute3d", "chute2d"])
def test_chute_flows_downslope_faster_with_height(which, request):
    folder = request.getfixturevalue(which)
    meta = json.loads((folder / "case.json").read_text())
    n_all = meta["derived"]["n_atoms"]
    assert n_all == meta["derived"]["n_flowing"] + meta["derived"]["n_base"]
    fr = _no_lost_atoms(folder, n_all)
    depth = meta["depth_axis"]
    late = fr[len(fr) // 2:]  # second half of the run: time average of a developed flow
    h = np.concatenate([f[depth][f["type"] < 3] for f in late])
    vx = np.concatenate([f["vx"][f["type"] < 3] for f in late])
    # base grains are frozen
    assert all(np.all(f["vx"][f["type"] == 3] == 0.0) for f in fr)
    # downslope flow: the mean velocity is positive and well above its noise
    assert vx.mean() > 0.05
    layers = _layer_means(h, vx, 4)
    # time-averaged velocity grows with height above the base: strictly, layer by layer
    assert np.all(np.diff(layers) > 0), layers
    assert layers[-1] > 3 * max(layers[0], 1e-3)


def test_shear_cell_linear_profile_zero_net_force_and_percolation(shear):
    meta = json.loads((shear / "case.json").read_text())
    n = meta["derived"]["n_flowing"]
    fr = _no_lost_atoms(shear, n)
    gdot = meta["case"]["cell"]["shear_rate"]
    box = meta["derived"]["geometry"]["box"]
    # time-averaged streamwise velocity vs height: linear with the imposed slope (5 %)
    z = np.concatenate([np.mod(f["z"] - f["box"][2][0], box) for f in fr])
    vx = np.concatenate([f["vx"] for f in fr])
    slope, _ = np.polyfit(z, vx, 1)
    assert slope == pytest.approx(gdot, rel=0.05)
    # residuals of the layer means from the line stay within 10 % of the velocity range
    layers = _layer_means(z, vx, 7)
    centres = (np.arange(7) + 0.5) * box / 7
    fit = np.polyval(np.polyfit(centres, layers, 1), centres)
    assert np.max(np.abs(layers - fit)) < 0.1 * gdot * box
    # net applied force zero: contact forces cancel pairwise, buoyancy forces by construction
    for f in fr:
        net = np.array([f["fx"].sum(), f["fy"].sum(), f["fz"].sum()])
        assert np.all(np.abs(net) < 1e-9 * np.abs(f["fz"]).sum() + 1e-9)
    # the rising species moves up relative to the falling one, by more than its noise
    rising_type = 2 if meta["case"]["cell"].get("rising", "large") == "large" else 1
    dz = fr[-1]["zu"] - fr[0]["zu"]
    r = fr[0]["type"] == rising_type
    spread = dz.std() / np.sqrt(r.sum())
    assert dz[r].mean() - dz[~r].mean() > 5 * spread
    # the script applies the derived buoyancy, which is 2 b M_f / M and -2 b M_r / M of the
    # dumped masses (Bancroft & Johnson 2021, section 2): to 1e-12 against the derived
    # numbers, to 1e-9 against the masses (the dump prints 10 significant digits)
    acc = meta["derived"]["buoyancy_acceleration"]
    log = (shear / "log.lammps").read_text()
    printed = [ln.split() for ln in log.splitlines() if ln.startswith("segflow buoyancy")]
    assert printed, "no buoyancy line in the log"
    b_r, b_f = float(printed[-1][3]), float(printed[-1][5])
    rising_name = "large" if rising_type == 2 else "small"
    falling_name = "small" if rising_type == 2 else "large"
    assert b_r == pytest.approx(acc[rising_name], rel=1e-12)
    assert b_f == pytest.approx(acc[falling_name], rel=1e-12)
    m = fr[0]["mass"]
    b = meta["case"]["cell"]["buoyancy"]
    assert b_r == pytest.approx(2 * b * m[~r].sum() / m.sum(), rel=1e-9)
    assert b_f == pytest.approx(-2 * b * m[r].sum() / m.sum(), rel=1e-9)
    # equal volumes: phi_r w_r + phi_f w_f = 0 (Bancroft & Johnson 2021, section 3) to 1e-6
    vol = fr[0]["radius"] ** 3
    assert abs((vol * dz).sum()) < 1e-6 * (vol * np.abs(dz)).sum()


def test_annular_velocity_positive_and_decays_from_inner_wall(annular):
    meta = json.loads((annular / "case.json").read_text())
    n_all = meta["derived"]["n_atoms"]
    fr = _no_lost_atoms(annular, n_all)
    geom = meta["derived"]["geometry"]
    late = fr[2:]
    r_all, vt_all = [], []
    for f in late:
        m = f["type"] < 3
        x, y = f["x"][m], f["y"][m]
        r = np.hypot(x, y)
        r_all.append(r)
        vt_all.append((x * f["vy"][m] - y * f["vx"][m]) / r)
    r, vt = np.concatenate(r_all), np.concatenate(vt_all)
    assert r.min() > geom["inner_radius"] and r.max() < geom["outer_radius"]
    edges = np.linspace(geom["inner_radius"], geom["outer_radius"], 4)
    idx = np.clip(np.digitize(r, edges) - 1, 0, 2)
    prof = np.array([vt[idx == k].mean() for k in range(3)])
    assert np.all(prof > 0), prof  # the inner wall drags grains in +theta
    assert np.all(np.diff(prof) < 0), prof  # decays outward
    assert prof[0] > 2.5 * prof[-1]
    assert prof[0] < geom["wall_speed"]  # no grain outruns the wall on average
    # the rough inner wall drags the first layer at a good fraction of its speed
    assert prof[0] > 0.2 * geom["wall_speed"]
    # the wall grains turn rigidly with the wall: v_theta = Omega r, omega_z = Omega (1e-9)
    w = f_last = fr[-1]
    m = w["type"] == 4
    r_w = np.hypot(w["x"][m], w["y"][m])
    v_w = (w["x"][m] * w["vy"][m] - w["y"][m] * w["vx"][m]) / r_w
    assert np.allclose(v_w, geom["omega"] * r_w, rtol=1e-9)
    assert np.allclose(f_last["omegaz"][m], geom["omega"], rtol=1e-9)
    # the flat backstops behind the wall grains stay untouched: no grain leaks through
    f = fr[-1]
    assert np.abs(f["inner_fx"]).sum() == 0.0 and np.abs(f["outer_fx"]).sum() == 0.0
    # the turning wall grains drive the flow: the azimuthal contact force they exert on
    # flowing grains is positive (torque about +z on the material)
    types = dict(zip(f["id"].astype(int), f["type"].astype(int), strict=True))
    pos = {int(i): (x, y) for i, x, y in zip(f["id"], f["x"], f["y"], strict=True)}
    torque = 0.0
    for c in frames(annular / "contacts.dump")[-1:]:
        for k in range(len(c["id1"])):
            i, j = int(c["id1"][k]), int(c["id2"][k])
            fx = c["fnx"][k] + c["ftx"][k]
            fy = c["fny"][k] + c["fty"][k]
            if types[j] == 4 and types[i] < 3:  # force on flowing grain i from the wall
                x, y = pos[i]
            elif types[i] == 4 and types[j] < 3:  # force on j is the opposite
                x, y = pos[j]
                fx, fy = -fx, -fy
            else:
                continue
            torque += x * fy - y * fx
    assert torque > 0.0
    assert f["bottom_fz"].sum() >= 0
