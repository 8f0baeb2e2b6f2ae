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
