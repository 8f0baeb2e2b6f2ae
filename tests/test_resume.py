"""Checkpoint and resume: a DEM job killed mid-run continues from its restart file."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml
from dumpio import frames

from segflow.case import derive, load_case
from segflow.presets import preset
from segflow.run import run_case, thermo_table

pytestmark = pytest.mark.dem


@pytest.mark.parametrize("preset_name", ["shear-bancroft-johnson-2021-reduced",
"annular-coupled-ngf-reduced"])
def test_killed_run_resumes_from_checkpoint(preset_name, tmp_path):
    spec = preset(preset_name, run={"settle_time": 1.0, "duration": 3.0,
                                    "restart_interval": 0.5},
                  output={"dump_interval": 0.25, "thermo_interval": 0.05})
    if preset_name.startswith("shear"):
        spec["cell"]["box_d"] = 5.0
    # checkpoints on thermo rows (every 10th): the resumed run's fix print writes the row at
    # the checkpoint step again at its set-up, so the trimmed table must not keep it
    d = derive(load_case(spec))
    spec["run"]["restart_interval"] = 10 * d.thermo_every * d.timestep
    case = load_case(spec)
    assert case.run.restart_interval and derive(case).restart_every == 10 * d.thermo_every
    reference = run_case(case, tmp_path / "reference")

    # a job killed by the scheduler: SIGKILL once two checkpoints exist
    (tmp_path / "case.yaml").write_text(yaml.safe_dump(spec))
    folder = tmp_path / "killed"
    work = tmp_path / "killed.running"
    proc = subprocess.Popen(
        [sys.executable, "-m", "segflow.cli", "run", str(tmp_path / "case.yaml"), "-o",
         str(folder)], start_new_session=True,
    )
    deadline = time.time() + 120
    while not ((work / "restart.a").exists() and (work / "restart.b").exists()):
        assert proc.poll() is None, "the run ended before it could be killed"
        assert time.time() < deadline
        time.sleep(0.05)
    time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not folder.exists() and work.exists()

    resumed = run_case(case, folder, resume=True)
    info = json.loads((resumed / "run.json").read_text())["run"]["resumed_from"]
    assert info is not None and 0 < info["step"] < json.loads(
        (resumed / "case.json").read_text())["derived"]["run_steps"]

    ref_frames = frames(reference / "particles.dump")
    res_frames = frames(resumed / "particles.dump")
    # the same frames, each once, in order: nothing written twice or lost across the kill
    assert [f["step"] for f in res_frames] == [f["step"] for f in ref_frames]
    # up to the checkpoint the trajectories are identical (same seed, same engine)
    k = max(i for i, f in enumerate(ref_frames) if f["step"] <= info["step"])
    assert np.array_equal(ref_frames[k]["xu"], res_frames[k]["xu"])
    # After it the resumed run continues the same trajectory, not a new one. It is not
    # bitwise: at setup LAMMPS evaluates the damping with full-step instead of half-step
    # velocities and adds one step of tangential history again (a ~1e-4 perturbation), which
    # the flow's chaos then amplifies. So: displacements of the next frame agree to within a
    # small fraction of a grain diameter, far below the ~0.1-1 d a fresh start would give.
    d = json.loads((resumed / "case.json").read_text())["case"]["grains"]["d_small"]
    if k + 1 < len(ref_frames):
        moved = np.abs(ref_frames[k + 1]["xu"] - ref_frames[k]["xu"]).mean()
        dev = np.abs(ref_frames[k + 1]["xu"] - res_frames[k + 1]["xu"]).mean()
        assert dev < 0.05 * d and dev < 0.2 * max(moved, 1e-12) + 1e-9
    th_ref, th_res = thermo_table(reference), thermo_table(resumed)
    assert np.array_equal(th_ref["step"], th_res["step"])
    last_stage = int(np.flatnonzero(np.diff(th_ref["step"]) < 0)[-1]) + 1
    first_after = last_stage + int(np.argmax(th_ref["step"][last_stage:] > info["step"]))
    assert th_ref["step"][first_after] > info["step"]
    assert th_res["ke"][first_after] == pytest.approx(th_ref["ke"][first_after], rel=1e-3)
    assert len(res_frames[-1]["id"]) == len(ref_frames[-1]["id"])


def _thermo(path, steps):
    path.write_text("step\ttime\tke\n" + "".join(f"{s}\t{s * 1e-3:g}\t1.0\n" for s in steps))


@pytest.mark.parametrize("settle", [[0], [0, 500, 1000]], ids=["settle-shorter-than-a-row",
                                                                 "settle-with-rows"])
def test_a_resume_finds_the_production_rows_after_any_settle_stage(tmp_path, settle):
    """The production stage starts at the table's last step-0 row: a settle stage shorter than
    the thermo interval leaves only its own step-0 row, with no fall of the step counter
    between the stages (the SLURM time-limit resume met exactly this table)."""
    from segflow.run.outputs import trim_to_checkpoint

    every = 2000
    _thermo(tmp_path / "thermo.tsv", settle + list(range(0, 6 * every + 1, every)))
    assert trim_to_checkpoint(tmp_path, 4 * every, 10 * every, every) == ""
    rows = [int(ln.split("\t")[0]) for ln in
            (tmp_path / "thermo.tsv").read_text().splitlines()[1:]]
    assert rows == [*settle, 0, every, 2 * every, 3 * every]   # the checkpoint row goes
    # a production row lost in the middle is still damage
    _thermo(tmp_path / "thermo.tsv", [*settle, 0, every, 3 * every, 4 * every, 5 * every])
    why = trim_to_checkpoint(tmp_path, 4 * every, 10 * every, every)
    assert why == (f"thermo.tsv holds 3 rows of the production stage before step {4 * every} "
                   "where the run wrote 4")
