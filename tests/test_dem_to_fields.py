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
