"""The run driver: engine discovery, MPI, progress, failure handling, provenance."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from segflow.case import load_case
from segflow.engines.base import EngineError
from segflow.presets import preset
from segflow.run import run_case, thermo_table

pytestmark = pytest.mark.dem


def _tiny_shear():
    return load_case(preset("shear-bancroft-johnson-2021-reduced", cell={"box_d": 5.0},
                            run={"settle_time": 0.2, "duration": 0.1},
                            output={"dump_interval": 0.05, "thermo_interval": 0.002}))


def test_import_lammps_needs_no_exported_library_path():
    env = {k: v for k, v in os.environ.items() if k != "LD_LIBRARY_PATH"}
    code = ("import lammps; l = lammps.lammps(cmdargs=['-log', 'none', '-screen', 'none']); "
            "print(l.version()); l.close()")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, timeout=120, check=False)
    assert out.returncode == 0, out.stderr
    assert int(out.stdout.strip()) == 20250722


def test_serial_and_two_ranks_agree_before_chaos_sets_in(tmp_path):
    case = _tiny_shear()
    one = run_case(case, tmp_path / "np1")
    two = run_case(case, tmp_path / "np2", nprocs=2)
    t1, t2 = thermo_table(one), thermo_table(two)
    assert np.array_equal(t1["step"], t2["step"])
    assert np.all(t2["atoms"] == t2["atoms"][0])
    # the same trajectory up to round-off over the first 300 steps of the compression stage
    # (the step counter restarts at each stage, so take the leading rows only)
    first_stage = np.argmax(np.diff(t1["step"]) < 0) + 1
    early = slice(0, min(first_stage, int(np.searchsorted(t1["step"][:first_stage], 300)) + 1))
    assert np.allclose(t1["ke"][early], t2["ke"][early], rtol=1e-10, atol=1e-12)
    prov = json.loads((two / "run.json").read_text())
    assert prov["engine"]["nprocs"] == 2
    assert prov["engine"]["version"].startswith("22 Jul 2025")
    assert prov["case"]["name"] == case.name
    assert prov["software"]["segflow"]


def test_progress_reports_monotone_steps_and_completion(tmp_path):
    seen = []
    case = load_case(preset("chute-coupled-ngf-reduced", run={"settle_time": 2.0, "duration": 2.0}))
    run_case(case, tmp_path / "c", progress=seen.append, progress_interval=0.2)
    done = [p["done"] for p in seen]
    assert len(seen) >= 2
    assert done == sorted(done)
    assert seen[-1]["fraction"] == 1.0 and seen[-1]["stage"] == "finished"
    assert all(p["rate"] >= 0 for p in seen) and seen[-1]["rate"] > 0
    # 26 deg, above the angle of repose: still flowing at the end of the run
    flow = json.loads((tmp_path / "c" / "run.json").read_text())["run"]["flow"]
    assert flow["state"] == "flowing" and flow["ke_per_grain_end"] > 1e3 * flow["ke_threshold"]


def test_failed_run_leaves_no_finished_folder(tmp_path):
    case = load_case(preset("chute-coupled-ngf-reduced", run={"settle_time": 50.0}))
    with pytest.raises(EngineError, match="exceeded"):
        run_case(case, tmp_path / "killed", timeout=1.0)
    assert not (tmp_path / "killed").exists()
    assert (tmp_path / "killed.running" / "in.segflow").exists()
    assert not (tmp_path / "killed.running" / "run.json").exists()


def test_finished_folder_is_not_overwritten_silently(tmp_path):
    case = _tiny_shear()
    folder = run_case(case, tmp_path / "c")
    stamp = (folder / "run.json").read_text()
    with pytest.raises(FileExistsError):
        run_case(case, folder)
    assert (folder / "run.json").read_text() == stamp


def test_a_chute_below_its_angle_of_repose_comes_to_rest_and_says_so(tmp_path, capsys):
    """15 deg with friction 0.5 (tan 15 deg = 0.27, far below the bed's friction), 71 grains:
    the poured heap slides, rearranges and stops. Its kinetic energy per grain falls from
    ~0.3 m g d through rearrangements of 1e-5..1e-4 m g d to ~5e-9 m g d (elastic vibrations)
    and stays below 1e-6 m g d from t = 12 on; run.json and the terminal say it came to rest,
    and run.steady stops there instead of chunking on to max_duration."""
    from segflow.run.trackers import REST_KE_FRACTION

    case = load_case(preset("chute-coupled-ngf-reduced", contact={"restitution": 0.3},
                            cell={"angle_deg": 15.0, "length_d": 6.0, "width_d": 4.0,
                                  "height_d": 4.0},
                            run={"settle_time": 4.0, "duration": 14.0,
                                 "steady": {"max_duration": 28.0}},
                            output={"dump_interval": 5.0, "thermo_interval": 0.5}))
    assert case.contact.friction == 0.5
    folder = run_case(case, tmp_path / "rest")
    run = json.loads((folder / "run.json").read_text())["run"]
    flow = run["flow"]
    d = case.grains.d_small
    mgd = case.grains.density * np.pi / 6 * d**3 * 1.0 * d        # g = 1 in these units
    assert flow["state"] == "came to rest"
    assert flow["ke_threshold"] == pytest.approx(REST_KE_FRACTION * mgd, rel=1e-12)
    assert 8.0 < flow["t_rest"] < 13.6 and flow["ke_per_grain_end"] < 0.1 * flow["ke_threshold"]
    # the table agrees: every production row from t_rest on is below the threshold, the
    # one before it is not
    th = thermo_table(folder)
    prod = slice(int(np.flatnonzero(np.diff(th["step"]) < 0)[-1]) + 1, None)
    t, ke = th["time"][prod], th["ke"][prod] / run["atoms"]
    assert np.all(ke[t >= flow["t_rest"]] < flow["ke_threshold"])
    assert ke[t < flow["t_rest"]][-1] >= flow["ke_threshold"]
    assert ke.max() > 1e4 * flow["ke_threshold"]                  # it did flow first
    steady = run["steady"]
    assert steady["verdict"] == "came to rest" and steady["chunks"] == 1
    assert len(run["segments"]) == 1 and steady["hit_max_duration"] is False
    err = capsys.readouterr().err
    assert f"came to rest at t = {flow['t_rest']:g}" in err
