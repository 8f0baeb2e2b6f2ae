"""Regression on the tiny committed LAMMPS Lees-Edwards shear cell (300 grains, 6 frames).

Fixture: tests/data/postprocess/shear_cell/ (in.shear_cell, made by make_fixture.sh);
reference: reference.npz (made by make_reference.py).
"""

from __future__ import annotations

import importlib.util
import shutil
import subprocess

import numpy as np
import pytest
from pp_synth import DATA, VENV, lammps_env

import postprocess as pp

FIXTURE = DATA / "shear_cell"


def _reference_module():
    spec = importlib.util.spec_from_file_location("make_reference", DATA / "make_reference.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_matches_committed_reference():
    ref = np.load(FIXTURE / "reference.npz")
    got = _reference_module().compute()
    assert sorted(got) == sorted(ref.files)
    for key in ref.files:
        np.testing.assert_allclose(got[key], ref[key], rtol=1e-9, atol=1e-12, err_msg=key)


def test_contact_stress_integral_equals_lammps_virial():
    """Depth integral of the contact stress / Lz = LAMMPS's virial tensor (its transpose).

    LAMMPS stores virial_ab = sum b_a f_b; our contact stress is sum f_a b_b (Weinhart et al.
    2012). Frame 0 (force recomputed at setup) agrees to the dump precision; later frames to
    0.2 %: compute pair/local re-evaluates the tangential force after the history update.
    """
    vir = np.loadtxt(FIXTURE / "virial.txt")
    f = pp.profile_fields(FIXTURE, nbins=12, width=1.2)
    dz = np.diff(f.edges)
    sc = np.einsum("wbij,b->wij", f.stress_contact, dz) / (f.edges[-1] - f.edges[0])
    lmp = np.zeros_like(sc)
    for k, (a, b) in enumerate([(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)]):
        lmp[:, a, b] = vir[:, 1 + k]
    lmp_t = np.transpose(lmp, (0, 2, 1))     # LAMMPS gives only a<=b: compare f_b b_a
    for w in range(sc.shape[0]):
        p = np.trace(sc[w]) / 3
        rtol = 1e-4 if w == 0 else 2e-3
        np.testing.assert_allclose(np.diag(sc[w]), np.diag(lmp[w]), rtol=rtol)
        for a, b in [(0, 1), (0, 2), (1, 2)]:
            assert abs(sc[w, b, a] - lmp_t[w, b, a]) < rtol * 5 * p


def test_fixture_physics():
    case = pp.read_case(FIXTURE)
    f = pp.profile_fields(FIXTURE, nbins=12, width=1.2, window=6)
    fr = next(pp.iter_frames(FIXTURE))
    area = fr.box.lengths[0] * fr.box.lengths[1]
    dz = np.diff(f.edges)
    assert np.sum(f.density[0] * dz) * area == pytest.approx(fr.mass.sum(), rel=1e-10)
    np.testing.assert_allclose(f.stress_partial.sum(0), f.stress_total,
                               atol=1e-12 * np.abs(f.stress_total).max())
    # imposed Lees-Edwards shear rate 0.5, recovered from the coarse-grained velocity
    assert np.mean(f.shear_rate) == pytest.approx(case.shear_rate, rel=0.03)
    assert np.all(np.abs(f.shear_rate - case.shear_rate) < 0.1 * case.shear_rate)
    assert np.mean(f.phi) == pytest.approx(case.raw["derived"]["solid_fraction"], rel=1e-10)
    np.testing.assert_allclose(f.c_large + f.c_small, 1.0, atol=1e-12)
    assert np.all((f.mu > 0.3) & (f.mu < 0.7))


def test_mdanalysis_and_native_fields_agree():
    case = pp.read_case(FIXTURE)
    a = pp.profile_fields(FIXTURE, nbins=12, width=1.2, window=6)
    b = pp.profile_fields(case=case, frames_iter=pp.iter_frames(case, reader="mdanalysis"),
                          nbins=12, width=1.2, window=6)
    for name in ("phi", "velocity", "stress_total", "pressure"):
        np.testing.assert_allclose(getattr(b, name), getattr(a, name), rtol=1e-4, atol=1e-5,
                                   err_msg=name)


@pytest.mark.dem
@pytest.mark.slow
def test_fixture_script_reproduces_the_committed_dump(tmp_path):
    env = lammps_env()
    if env is None:
        pytest.skip("LAMMPS (lmp) is not installed")
    shutil.copy(FIXTURE / "in.shear_cell", tmp_path)
    lmp = VENV / "bin" / "lmp" if (VENV / "bin" / "lmp").exists() else "lmp"
    subprocess.run([str(lmp), "-in", "in.shear_cell", "-log", "none", "-screen", "none"],
                   cwd=tmp_path, env=env, check=True, timeout=120)
    for name in ("particles.dump", "contacts.dump"):
        assert (tmp_path / name).read_bytes() == (FIXTURE / name).read_bytes(), name
